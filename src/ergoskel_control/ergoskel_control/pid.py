"""Discrete PID torque controller: torque error in, motor current command out (BRIEF stage 7).

    i* = Kp e + Ki * integral(e) - Kd * d/dt(tau_measured) (filtered)      e = tau* - tau_measured

Gains are in A/(N.m) as in the seed (§3.2.2). Design choices, each the
textbook remedy for a known PID failure:

* derivative on the measurement, not the error, so a step in the setpoint
  gives no derivative kick; first-order filtered (time constant
  ``derivative_filter_tau_s``), discretised by backward Euler;
* the integrator stores Ki * integral(e) (amperes), so changing Ki leaves the
  output where it was; changes of Kp and Kd are made bumpless by moving the
  integrator by the jump they would cause (:meth:`Pid.set_params`);
* output clipped to +-``current_limit_a``; back-calculation anti-windup feeds
  the clipped excess back into the integrator with time constant
  ``antiwindup_tau_s``, so a long saturation does not leave a charged
  integrator behind;
* the integrator also tracks the current the drive was really given at the
  previous sample, when the caller passes it (``applied_a``): while the safety
  supervisor holds the motor at zero, or slows a command, the integrator
  follows what was applied instead of winding up, so a re-arm starts from
  where the motor is (tracking anti-windup with the same time constant);
* a non-finite setpoint or measurement commands 0 A and freezes the state.
"""

from __future__ import annotations

import dataclasses
import math

from ergoskel_common.params import build, param


@dataclasses.dataclass(frozen=True)
class PidParams:
    """Controller gains and limits (ROS node name ``pid``)."""

    kp: float = param(0.1, unit='A/(N.m)', low=0.0, high=10.0, doc='proportional gain Kp')
    ki: float = param(80.0, unit='A/(N.m.s)', low=0.0, high=1000.0, doc='integral gain Ki')
    kd: float = param(0.0, unit='A.s/(N.m)', low=0.0, high=1.0,
                      doc='derivative gain Kd (on the measured torque)')
    derivative_filter_tau_s: float = param(
        0.005, unit='s', low=1e-5, high=1.0, doc='time constant of the derivative low-pass')
    antiwindup_tau_s: float = param(
        0.002, unit='s', low=1e-5, high=1e3,
        doc='back-calculation time constant, at least one sample; larger unwinds slower')
    current_limit_a: float = param(
        12.0, unit='A', low=0.1, high=100.0,
        doc='motor current command limit (the seed drew 8-9 A at its peak)')
    sample_period_s: float = param(0.001, unit='s', low=1e-5, high=0.1, read_only=True,
                                   doc='controller period; the seed sampled at 1 kHz')
    loop_max_wait_samples: int = param(
        2, unit='samples', low=0, high=1000, read_only=True,
        doc='live graph only: setpoints that may queue while the PID waits for the drive '
            'to answer its last command; past that it acts on the newest answer (the replay '
            'never waits: it has no transport)')

    def check(self) -> str | None:
        if self.antiwindup_tau_s < self.sample_period_s:
            return (f'antiwindup_tau_s ({self.antiwindup_tau_s} s) must be at least one sample '
                    f'({self.sample_period_s} s), or the integrator overshoots its correction: '
                    f'set pid.antiwindup_tau_s to {self.sample_period_s:g} s or more, or run at '
                    f'{1.0 / self.antiwindup_tau_s:g} Hz or faster')
        return None


class Pid:
    """One PID loop; :meth:`step` once per sample."""

    def __init__(self, params: PidParams | None = None) -> None:
        self.params = params or PidParams()
        self.reset()

    def reset(self) -> None:
        """Forget all history: zero integrator and derivative state."""
        self._i_a = 0.0          # integrator, A
        self._d_a = 0.0          # filtered derivative term, A
        self._y_prev = math.nan  # last measurement, N.m
        self._e_prev = 0.0       # last error, N.m
        self._u_prev = math.nan  # last command, A (NaN: none to compare the applied one with)

    def set_params(self, values: dict | PidParams) -> PidParams:
        """Apply new gains without a jump in the output; returns the new params.

        Raises :class:`ergoskel_common.params.ParamError` and changes nothing
        if a value is refused.
        """
        new = values if isinstance(values, PidParams) else build(PidParams, values, self.params)
        old = self.params
        if new.sample_period_s != old.sample_period_s:
            self.reset()
        else:
            # Keep Kp*e + I + D unchanged at the last sample.
            d_new = self._d_a * (new.kd / old.kd) if old.kd > 0.0 else 0.0
            self._i_a += (old.kp - new.kp) * self._e_prev + (self._d_a - d_new)
            self._d_a = d_new
        self.params = new
        return new

    def step(self, setpoint_nm: float, measured_nm: float, applied_a: float | None = None
             ) -> float:
        """Current command [A] for this sample.

        ``applied_a`` is the current the drive was given for the previous
        sample (the supervisor's output), if known.
        """
        if not (math.isfinite(setpoint_nm) and math.isfinite(measured_nm)):
            self._u_prev = math.nan
            return 0.0
        p = self.params
        dt = p.sample_period_s
        if applied_a is not None and math.isfinite(applied_a) and self._u_prev == self._u_prev:
            self._i_a += dt * (applied_a - self._u_prev) / p.antiwindup_tau_s
        e = setpoint_nm - measured_nm
        if p.kd > 0.0 and self._y_prev == self._y_prev:  # not NaN: a previous sample exists
            tf = p.derivative_filter_tau_s
            self._d_a = (tf * self._d_a - p.kd * (measured_nm - self._y_prev)) / (tf + dt)
        u = p.kp * e + self._i_a + self._d_a
        lim = p.current_limit_a
        u_sat = lim if u > lim else (-lim if u < -lim else u)
        self._i_a += dt * (p.ki * e + (u_sat - u) / p.antiwindup_tau_s)
        self._y_prev = measured_nm
        self._e_prev = e
        self._u_prev = u_sat
        return u_sat
