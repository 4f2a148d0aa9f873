"""The load in the hands, found online from the insole (docs/dynamics.md, "The load").

The right insole carries half of both feet, so the whole body stands on
``2 F``. Standing still without a load it reads the standing weight ``W_0``
(``standing_weight_n``, or the mean over the first ``baseline_s`` of quiet
stance: torso upright within ``engage_start_rad``, still). Still means torso
and hip slower than ``still_rate_rad_s`` and the torso's angular acceleration
below ``still_acc_rad_s2``, for ``still_s`` at least, so that the
deceleration into a pose has died out of the force. The rise above it, as a mass, is

    e = (2 F_f - W_0) / g          F_f: F low-passed (two first-order stages)

but only while the body is still is ``e`` the load: moving, the body's own
accelerations move the sole force as much as a box does. So the estimate is
a state machine, stepped once per insole sample:

* ``NO_LOAD`` (0): mass 0. Torso flexed beyond ``engage_start_rad``, still,
  and ``e`` above ``load_on_kg``: the hands are taking a load -> ``LIFTING``.
* ``LIFTING`` (1): the load may still rest on the floor; the mass is what the
  hands carry, ``e`` (0 to ``max_load_kg``), followed while still. When the
  body starts to move (a rate or the acceleration over its limit) it has
  lifted off -> ``HOLDING`` with the last still mass, or back to ``NO_LOAD``
  if that is below ``load_on_kg``; ``e`` falling below ``load_off_kg`` while
  still -> ``NO_LOAD``.
* ``HOLDING`` (2): the mass is held while moving and followed while still
  (a set-down shows as ``e`` falling); ``e`` below ``load_off_kg`` while
  still -> ``NO_LOAD``.

A box on the floor thus counts zero until the hands take its weight, and a
lift's accelerations never change the mass. Before the standing weight is
known the load is 0 (the static upper-body moment still counts). A sample
with a non-finite input changes nothing and reports the last estimate.
"""

from __future__ import annotations

import enum
import math

from .required_torque import G_M_PER_S2, TorqueParams


class LoadState(enum.IntEnum):
    NO_LOAD = 0
    LIFTING = 1
    HOLDING = 2


class LowPass2:
    """Two first-order low-pass stages in series, exact for the step ``dt`` given."""

    def __init__(self) -> None:
        self.y1 = self.y2 = math.nan

    def step(self, x: float, dt_s: float, tau_s: float) -> float:
        if self.y1 != self.y1:  # first sample: start settled
            self.y1 = self.y2 = x
            return x
        k = 1.0 - math.exp(-dt_s / tau_s)
        self.y1 += k * (x - self.y1)
        self.y2 += k * (self.y1 - self.y2)
        return self.y2


class LoadEstimator:
    """Load in the hands [kg] and its state from the insole force and the device rates."""

    def __init__(self) -> None:
        self.state = LoadState.NO_LOAD
        self.mass_kg = 0.0           # what the state machine reads
        self.slewed_kg = 0.0         # the same, rate-limited: what the moment uses
        self.force = LowPass2()
        self.force_n = math.nan      # both feet, filtered
        self._sum_n = 0.0            # quiet-stance samples towards the standing weight
        self._quiet_s = 0.0
        self._still_s = 0.0          # how long torso and hip have been still
        self.measured_weight_n = math.nan

    def standing_weight_n(self, p: TorqueParams) -> float:
        return p.standing_weight_n if p.standing_weight_n > 0.0 else self.measured_weight_n

    def step(self, dt_s: float, foot_force_n: float, torso_rad: float, torso_rate: float,
             hip_rate: float, torso_acc: float, p: TorqueParams) -> tuple[float, LoadState]:
        """Advance one insole sample ``dt_s`` after the last; returns (mass kg, state).

        ``torso_acc`` is the torso's angular acceleration, low-passed like the force.
        The mass returned changes by at most ``load_rate_kg_s``: a state change is
        not a step in the torque command.
        """
        if not all(map(math.isfinite, (dt_s, foot_force_n, torso_rad, torso_rate, hip_rate,
                                       torso_acc))) or dt_s <= 0.0:
            return self.slewed_kg, self.state
        self._read(dt_s, foot_force_n, torso_rad, torso_rate, hip_rate, torso_acc, p)
        step = p.load_rate_kg_s * dt_s
        self.slewed_kg += min(max(self.mass_kg - self.slewed_kg, -step), step)
        return self.slewed_kg, self.state

    def _read(self, dt_s, foot_force_n, torso_rad, torso_rate, hip_rate, torso_acc, p):
        f = self.force_n = self.force.step(2.0 * foot_force_n, dt_s, p.force_filter_s)
        slow = (abs(torso_rate) < p.still_rate_rad_s and abs(hip_rate) < p.still_rate_rad_s
                and abs(torso_acc) < p.still_acc_rad_s2)
        self._still_s = self._still_s + dt_s if slow else 0.0
        # Slow for still_s: the deceleration into a pose has died out of the filtered force.
        still = self._still_s >= p.still_s
        if self._quiet_s < p.baseline_s and still and torso_rad < p.engage_start_rad:
            self._sum_n += 2.0 * foot_force_n * dt_s
            self._quiet_s += dt_s
            if self._quiet_s >= p.baseline_s:
                self.measured_weight_n = self._sum_n / self._quiet_s
        w0 = self.standing_weight_n(p)
        if p.load_mode == 'fixed':
            self.mass_kg = self.slewed_kg = p.load_mass_kg
            self.state = LoadState.HOLDING
            return
        if not math.isfinite(w0):
            return
        rise = min(max((f - w0) / G_M_PER_S2, 0.0), p.max_load_kg)
        if self.state == LoadState.NO_LOAD:
            if still and torso_rad > p.engage_start_rad and rise > p.load_on_kg:
                self.state, self.mass_kg = LoadState.LIFTING, rise
        elif self.state == LoadState.LIFTING:
            if not slow:
                if self.mass_kg >= p.load_on_kg:
                    self.state = LoadState.HOLDING
                else:
                    self.state, self.mass_kg = LoadState.NO_LOAD, 0.0
            elif rise < p.load_off_kg:
                self.state, self.mass_kg = LoadState.NO_LOAD, 0.0
            else:
                self.mass_kg = rise
        elif still:  # HOLDING
            if rise < p.load_off_kg:
                self.state, self.mass_kg = LoadState.NO_LOAD, 0.0
            else:
                self.mass_kg = rise
