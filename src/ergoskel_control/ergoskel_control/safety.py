"""The safety supervisor: the last word on the current the motor gets.

It sits between the PID and the motor drive, so whatever the estimation and the
controller do, the current that reaches the motor obeys, at every sample:

* ``|i| <= i_max``, the smaller of ``max_current_a`` and ``max_joint_torque_nm``
  over the drive's joint torque per ampere.
* While the wearer stands upright, a flexing command (the one that pushes the
  wearer forward) is cut to at most ``max_upright_flexing_a``: enough for the
  motor to cancel the torque of its own rotor, reflected through the gear
  (about 0.9 A in a brisk stoop), and no more. Upright, the required torque
  is zero by design, so that is all a flexing current may do there.
* ``|i[k] - i[k-1]| <= max_torque_rate_nm_per_s * dt / joint_torque_per_amp``:
  the joint torque it commands never jerks faster than the rate limit, when
  engaging, when stopping and when re-arming alike. The one change it lets
  through faster is the upright cut above, always toward zero.
* After a fault the current ramps to zero, from wherever it was, within
  ``stop_ramp_s``; a stale input is a fault ``stale_timeout_s`` after its last
  fresh sample. Zero command is therefore reached at most
  ``stale_timeout_s + stop_ramp_s`` (0.12 s by default) after any input stops.

A fault latches: the command stays zero after the fault clears until the
supervisor is re-armed, by a deliberate call (:meth:`Supervisor.rearm`, refused
unless every input is sound and the wearer stands upright) or, for faults other
than the emergency stop, automatically once every input has been sound and the
wearer upright for ``auto_rearm_s`` (0 turns that off). The emergency stop only
clears by a deliberate re-arm. Every trip and re-arm is an :class:`Event`.

The checks of the readings themselves (finite, within the joint's range,
force not negative or saturated, COP on the foot, inputs fresh, insole not
frozen) are :func:`reading_faults`, which the replay calls on a whole trial's
arrays at once and a node on one sample's floats: one formula, both ways
(``ergoskel_common.elementwise``).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import operator

import numpy as np

from ergoskel_common import elementwise as E
from ergoskel_common.params import param

# The default drive: Kt (0.1157 N.m/A, seed Table 1) through the 60:1 gear.
_JOINT_TORQUE_PER_AMP = 0.1157 * 60.0


class Fault(enum.IntFlag):
    """Why the supervisor stopped the motor; several can hold at once."""

    STALE_INPUT = 1 << 0        # no fresh sample within stale_timeout_s
    CLOCK_JUMP = 1 << 1         # sample clock went back, repeated, or skipped ahead
    OUT_OF_ORDER = 1 << 2       # a message stamped before its predecessor
    NON_FINITE = 1 << 3         # NaN or infinite reading
    ANGLE_RANGE = 1 << 4        # torso or hip angle outside the joint's range
    HIP_SPEED_RANGE = 1 << 5    # hip speed reading beyond what a person does
    FORCE_NEGATIVE = 1 << 6     # an insole voltage below min_voltage_v (negative force)
    SATURATED = 1 << 7          # a sensor at full scale: its force is unknown
    COP_OUTSIDE = 1 << 8        # loaded foot with its COP off the sole
    FROZEN = 1 << 9             # insole readings bit-identical for frozen_timeout_s
    OVER_CURRENT = 1 << 10      # measured armature current beyond max_current_a
    OVER_VOLTAGE = 1 << 11      # drive voltage beyond max_voltage_v
    OVER_SPEED = 1 << 12        # motor shaft speed beyond max_motor_speed_rad_s
    COMMAND_INVALID = 1 << 13   # non-finite controller command
    ESTOP = 1 << 14             # emergency stop
    DRIVE = 1 << 15             # the motor's drive reported a fault (ergoskel_drive)


def fault_names(bits: int) -> list[str]:
    """The names of the faults set in ``bits``, lowest bit first."""
    return [f.name.lower() for f in Fault if bits & f]


def describe(bits: int, p: SafetyParams) -> str:
    """What the faults in ``bits`` mean, for a person reading the log."""
    say = {
        Fault.STALE_INPUT: f'an input has had no fresh sample for {1e3 * p.stale_timeout_s:g} ms',
        Fault.CLOCK_JUMP: 'the sample clock jumped, repeated or went back',
        Fault.OUT_OF_ORDER: 'a message arrived stamped before its predecessor',
        Fault.NON_FINITE: 'a reading is NaN or infinite',
        Fault.ANGLE_RANGE: 'a device angle is outside the joint range',
        Fault.HIP_SPEED_RANGE: f'hip speed reading beyond {p.max_hip_speed_rad_s:g} rad/s',
        Fault.FORCE_NEGATIVE: f'an insole voltage below {p.min_voltage_v:g} V (negative force)',
        Fault.SATURATED: 'an insole sensor is saturated: its force is unknown',
        Fault.COP_OUTSIDE: 'the loaded foot has its COP off the sole',
        Fault.FROZEN: f'insole readings frozen for {1e3 * p.frozen_timeout_s:g} ms',
        Fault.OVER_CURRENT: f'motor current beyond {p.max_current_a:g} A',
        Fault.OVER_VOLTAGE: f'drive voltage beyond {p.max_voltage_v:g} V',
        Fault.OVER_SPEED: f'motor speed beyond {p.max_motor_speed_rad_s:g} rad/s',
        Fault.COMMAND_INVALID: 'the controller command is not finite',
        Fault.ESTOP: 'emergency stop',
        Fault.DRIVE: 'the motor drive reported a fault (ergoskel/drive on /diagnostics says '
                     'which)',
    }
    return '; '.join(say[f] for f in Fault if bits & f)


@dataclasses.dataclass(frozen=True)
class SafetyParams:
    """Limits, watchdog and plausibility ranges (ROS node name ``safety``).

    All read-only: a safety limit is set when the supervisor starts, never
    tuned while someone wears the device.
    """

    max_joint_torque_nm: float = param(
        80.0, read_only=True, unit='N.m', low=0.0, high=200.0,
        doc='largest motor torque at the hip; the stoop with 10 kg needs 65')
    max_torque_rate_nm_per_s: float = param(
        1500.0, read_only=True, unit='N.m/s', low=1.0, high=20000.0,
        doc='largest rate of change of the commanded motor torque; a normal lift '
            'peaks near 1000')
    max_current_a: float = param(12.0, read_only=True, unit='A', low=0.0, high=100.0,
                                 doc='largest current command, and the over-current trip')
    max_voltage_v: float = param(
        46.0, read_only=True, unit='V', low=1.0, high=400.0,
        doc='drive voltage trip; near the 48 V supply the drive loses control of the current')
    max_motor_speed_rad_s: float = param(
        380.0, read_only=True, unit='rad/s', low=1.0, high=5000.0,
        doc='motor shaft speed trip, below the 415 rad/s no-load speed at 48 V')
    max_upright_flexing_a: float = param(
        1.5, read_only=True, unit='A', low=0.0, high=100.0,
        doc='largest flexing (forward-pushing) current while upright: what cancelling the '
            "rotor's reflected inertia takes (0.9 A in the bundled stoop)")
    joint_torque_per_amp_nm_per_a: float = param(
        _JOINT_TORQUE_PER_AMP, read_only=True, unit='N.m/A', low=1e-3, high=1000.0,
        doc="the drive's joint torque per ampere, Kt times gear ratio (motor defaults)")
    stale_timeout_s: float = param(
        0.02, read_only=True, unit='s', low=0.0, high=1.0,
        doc='an input with no fresh sample for longer is a fault (20 samples at 1 kHz)')
    stop_ramp_s: float = param(
        0.1, read_only=True, unit='s', low=0.0, high=2.0,
        doc='time to ramp the current from its limit to zero after a fault')
    upright_rad: float = param(
        math.radians(5.0), read_only=True, unit='rad', low=0.0, high=math.radians(45.0),
        doc='torso flexion below which the wearer counts as upright (re-arm needs it)')
    auto_rearm_s: float = param(
        1.0, read_only=True, unit='s', low=0.0, high=600.0,
        doc='re-arm by itself after a non-e-stop fault once inputs are sound and the wearer '
            'has stood upright this long; 0 = only a deliberate re-arm')
    torso_range_rad: tuple = param(
        (math.radians(-30.0), math.radians(120.0)), read_only=True, unit='rad',
        low=-math.pi, high=math.pi, doc='plausible torso flexion [min, max]')
    hip_range_rad: tuple = param(
        (math.radians(-30.0), math.radians(140.0)), read_only=True, unit='rad',
        low=-math.pi, high=math.pi, doc='plausible hip flexion [min, max]')
    max_hip_speed_rad_s: float = param(
        8.0, read_only=True, unit='rad/s', low=0.1, high=100.0,
        doc='fastest plausible hip speed reading; a lift peaks near 2.6')
    min_voltage_v: float = param(
        -0.1, read_only=True, unit='V', low=-10.0, high=0.0,
        doc='an insole voltage below this is a negative force reading: a wiring fault '
            '(the amplifier outputs 0 V and up)')
    foot_length_m: float = param(0.27, read_only=True, unit='m', low=0.1, high=0.4,
                                 doc='sole length; a loaded COP must lie on [0, this]')
    cop_min_load_n: float = param(
        20.0, read_only=True, unit='N', low=0.0, high=1000.0,
        doc='foot load above which the COP is checked (below it the COP is undefined)')
    frozen_timeout_s: float = param(
        0.05, read_only=True, unit='s', low=0.0, high=10.0,
        doc='all insole voltages bit-identical this long means a frozen sensor; 0 = off')
    sample_period_s: float = param(0.001, read_only=True, unit='s', low=1e-5, high=0.1,
                                   doc='supervisor period, the sample period')
    loop_max_wait_samples: int = param(
        2, unit='samples', low=0, high=1000, read_only=True,
        doc='live graph only: setpoints that may queue while the supervisor waits for the drive '
            'to answer its last command; past that it acts on the newest answer (the replay '
            'never waits: it has no transport)')

    def check(self) -> str | None:
        for name in ('torso_range_rad', 'hip_range_rad'):
            lo, hi = getattr(self, name)
            if not lo < hi:
                return f'{name}: the minimum ({lo:.3f}) must be below the maximum ({hi:.3f})'
        if self.stop_ramp_s > 0.0 and self.stop_rate_a_per_s > self.rate_a_per_s:
            return (f'stop_ramp_s ({self.stop_ramp_s} s) stops faster than '
                    f'max_torque_rate_nm_per_s allows; make it at least '
                    f'{self.current_limit_a / self.rate_a_per_s:.4f} s')
        return None

    @property
    def current_limit_a(self) -> float:
        """The current bound that both torque and current limits imply [A]."""
        return min(self.max_current_a,
                   self.max_joint_torque_nm / self.joint_torque_per_amp_nm_per_a)

    @property
    def rate_a_per_s(self) -> float:
        return self.max_torque_rate_nm_per_s / self.joint_torque_per_amp_nm_per_a

    @property
    def stop_rate_a_per_s(self) -> float:
        return math.inf if self.stop_ramp_s == 0.0 else self.current_limit_a / self.stop_ramp_s

    @property
    def zero_within_s(self) -> float:
        """Bound from an input going quiet to zero current [s]."""
        return self.stale_timeout_s + self.stop_ramp_s


@dataclasses.dataclass
class FrozenRun:
    """Carry-over of the frozen-insole check between samples (the last row and its run)."""

    last: tuple | None = None
    run: int = 0


def frozen_flag(row, p: SafetyParams, state: FrozenRun) -> bool:
    """Whether this sample's insole readings ``row`` (floats) have equalled the rows before
    them for at least ``frozen_timeout_s``; ``state`` carries the run to the next sample."""
    if p.frozen_timeout_s == 0.0:
        return False
    last = state.last
    # Element by element: a tuple's == would take a NaN for equal to itself.
    same = last is not None and len(last) == len(row) and all(map(operator.eq, row, last))
    state.last, state.run = tuple(row), state.run + 1 if same else 0
    return state.run * p.sample_period_s >= p.frozen_timeout_s


def frozen_flags(rows: np.ndarray, p: SafetyParams, state: FrozenRun) -> np.ndarray:
    """:func:`frozen_flag` of each row of ``rows`` (one sample each), in order, on the whole
    array at once; ``state`` is left as the last row leaves it."""
    n = len(rows)
    if p.frozen_timeout_s == 0.0 or n == 0:
        return np.zeros(n, dtype=bool)
    rows = np.asarray(rows, dtype=float).reshape(n, -1)
    last = state.last
    same = np.empty(n, dtype=bool)
    same[0] = (last is not None and len(last) == rows.shape[1]
               and all(map(operator.eq, rows[0].tolist(), last)))
    same[1:] = np.all(rows[1:] == rows[:-1], axis=1)  # NaN equals nothing, as in frozen_flag
    k = np.arange(n)
    reset = np.maximum.accumulate(np.where(same, -1, k))   # the last row that broke the run
    run = np.where(reset >= 0, k - reset, state.run + k + 1)
    state.last, state.run = tuple(rows[-1].tolist()), int(run[-1])
    return run * p.sample_period_s >= p.frozen_timeout_s


def reading_faults(p: SafetyParams, *, voltage_v, force_n, saturated, total_force_n, cop_m,
                   torso_rad, hip_rad, hip_rate_rad_s, insole_age_s, joints_age_s,
                   frozen=None):
    """Fault bits of the readings: of each sample, as an int64 array, from arrays (one value
    per sample; insole values (n, 4)); or of one sample, as an int, from floats (insole
    values four floats, ``saturated`` four bools).

    Ages are how old the newest insole and joint readings are at the sample
    [s]; ``frozen`` is :func:`frozen_flag`'s answer, if checked.
    """
    if E.is_sample(voltage_v):
        bits = 0
        for mask, fault in _reading_checks(
                p, voltage_v, force_n, saturated, total_force_n, cop_m, torso_rad, hip_rad,
                hip_rate_rad_s, insole_age_s, joints_age_s, frozen):
            if mask:
                bits |= fault
        return bits
    torso = np.asarray(torso_rad, dtype=float)
    with np.errstate(invalid='ignore'):
        checks = _reading_checks(
            p, np.atleast_2d(voltage_v), np.atleast_2d(force_n), np.atleast_2d(saturated),
            *(np.asarray(x, dtype=float) for x in (total_force_n, cop_m)), torso,
            *(np.asarray(x, dtype=float) for x in (hip_rad, hip_rate_rad_s, insole_age_s,
                                                   joints_age_s)),
            None if frozen is None else np.asarray(frozen, dtype=bool))
    bits = np.zeros(torso.shape, dtype=np.int64)
    for mask, fault in checks:
        bits |= np.where(mask, fault, 0)
    return bits


def _reading_checks(p, voltage_v, force_n, saturated, total, cop, torso, hip, rate,
                    insole_age_s, joints_age_s, frozen) -> list:
    """(mask, fault bit) of each check: floats and bools of one sample, or arrays."""
    volts, forces = E.columns(voltage_v), E.columns(force_n)

    def any_of(masks):
        out = masks[0]
        for m in masks[1:]:
            out = out | m
        return out

    bad = E.not_finite
    checks = [
        (any_of([bad(v) for v in volts] + [bad(f) for f in forces]
                + [bad(torso), bad(hip), bad(rate), bad(total)]), Fault.NON_FINITE),
        ((torso < p.torso_range_rad[0]) | (torso > p.torso_range_rad[1])
         | (hip < p.hip_range_rad[0]) | (hip > p.hip_range_rad[1]), Fault.ANGLE_RANGE),
        (abs(rate) > p.max_hip_speed_rad_s, Fault.HIP_SPEED_RANGE),
        (any_of([v < p.min_voltage_v for v in volts]), Fault.FORCE_NEGATIVE),
        (any_of(E.columns(saturated, bool)), Fault.SATURATED),
        ((total > p.cop_min_load_n) & E.logical_not((cop >= 0.0) & (cop <= p.foot_length_m)),
         Fault.COP_OUTSIDE),
        ((insole_age_s > p.stale_timeout_s) | (joints_age_s > p.stale_timeout_s),
         Fault.STALE_INPUT),
    ]
    if frozen is not None:
        checks.append((frozen, Fault.FROZEN))
    return [(mask, int(fault)) for mask, fault in checks]


@dataclasses.dataclass(frozen=True)
class Event:
    """A trip, a re-arm, or a refused re-arm, with the sample stamp it happened at."""

    stamp_ns: int
    kind: str            # 'trip' | 'rearm' | 'rearm_refused'
    faults: int          # the fault bits it concerns
    message: str

    @property
    def level(self) -> int:
        """The diagnostic_msgs/DiagnosticStatus level: ERROR a trip, WARN a refusal, OK a re-arm."""
        return {'trip': 2, 'rearm_refused': 1, 'rearm': 0}[self.kind]

    def values(self) -> dict:
        """The DiagnosticStatus key/values of this event."""
        return {'event': self.kind, 'faults': ','.join(fault_names(self.faults)),
                'stamp_ns': self.stamp_ns}

    def as_dict(self) -> dict:
        return {'stamp_ns': self.stamp_ns, 'kind': self.kind, 'faults': fault_names(self.faults),
                'message': self.message}


ARMED, STOPPED, ESTOPPED = 0, 1, 2  # supervisor states, as published
_ESTOP = int(Fault.ESTOP)


class Supervisor:
    """Gate the controller's current command; :meth:`step` once per sample."""

    def __init__(self, params: SafetyParams | None = None) -> None:
        self.params = p = params or SafetyParams()
        # Limits derived once: the parameters are read-only, and step() runs every sample.
        self._over_current_a = p.max_current_a * 1.05 + 0.1  # 5 % + 0.1 A: sensor noise
        self._limit_a = p.current_limit_a
        self._step_a = p.rate_a_per_s * p.sample_period_s
        self._stop_step_a = p.stop_rate_a_per_s * p.sample_period_s
        # Fault bits are plain ints here: an IntFlag's & or | costs 0.7 us, and the state is
        # asked every sample, stopped or not.
        self.latched = 0            # fault bits held since the last re-arm
        self.current_a = 0.0        # last current let through
        self.events: list[Event] = []
        self._estop = False
        self._sound_since_ns: int | None = None  # sound and upright since this stamp
        self.last_faults = None     # every fault seen at the last step (None: no step yet)
        self._last_upright = False

    @property
    def state(self) -> int:
        if self.latched & _ESTOP:
            return ESTOPPED
        return STOPPED if self.latched else ARMED

    def estop(self, stamp_ns: int, reason: str = 'emergency stop requested') -> None:
        """Latch the emergency stop; the next :meth:`step` ramps the current to zero."""
        self._estop = True
        if not self.latched & _ESTOP:
            self.latched |= _ESTOP
            self.events.append(Event(stamp_ns, 'trip', _ESTOP, reason))

    def rearm(self, stamp_ns: int, reason: str = 'deliberate re-arm') -> tuple[bool, str]:
        """Clear every latched fault if the last sample was sound and upright."""
        if not self.latched:
            return True, 'already armed'
        why = None
        if self.last_faults:
            why = f'faults still present: {describe(self.last_faults, self.params)}'
        elif self.last_faults is None:
            why = 'no sample seen yet: the posture of the wearer is unknown'
        elif not self._last_upright:
            why = 'the wearer is not upright'
        if why:
            self.events.append(Event(stamp_ns, 'rearm_refused', self.latched, why))
            return False, why
        self._clear(stamp_ns, reason)
        return True, 're-armed'

    def _clear(self, stamp_ns: int, reason: str) -> None:
        self.events.append(Event(stamp_ns, 'rearm', self.latched,
                                 f'{reason}; cleared {", ".join(fault_names(self.latched))}'))
        self.latched = 0
        self._estop = False
        self._sound_since_ns = None

    def step(self, stamp_ns: int, current_cmd_a: float, faults: int, torso_rad: float,
             measured_current_a: float = 0.0, measured_voltage_v: float = 0.0,
             measured_speed_rad_s: float = 0.0) -> float:
        """The current [A] the motor gets for this sample.

        ``faults`` are this sample's reading faults (:func:`reading_faults`,
        plus clock faults); the measurements are the drive's answer to the
        previous sample.
        """
        p = self.params
        f = int(faults)
        if not math.isfinite(current_cmd_a):
            f |= Fault.COMMAND_INVALID
        if not (math.isfinite(measured_current_a) and math.isfinite(measured_voltage_v)
                and math.isfinite(measured_speed_rad_s)):
            f |= Fault.NON_FINITE
        if abs(measured_current_a) > self._over_current_a:
            f |= Fault.OVER_CURRENT
        if abs(measured_voltage_v) > p.max_voltage_v:
            f |= Fault.OVER_VOLTAGE
        if abs(measured_speed_rad_s) > p.max_motor_speed_rad_s:
            f |= Fault.OVER_SPEED
        f = int(f)
        upright = abs(torso_rad) <= p.upright_rad  # NaN is not upright
        self.last_faults, self._last_upright = f, upright

        new = f & ~self.latched
        if new:
            self.events.append(Event(stamp_ns, 'trip', new, 'stop: ' + describe(new, p)))
            self.latched |= new
        if self.latched and not self._estop and p.auto_rearm_s > 0.0:
            if f or not upright:
                self._sound_since_ns = None
            elif self._sound_since_ns is None:
                self._sound_since_ns = stamp_ns
            elif (stamp_ns - self._sound_since_ns) * 1e-9 >= p.auto_rearm_s:
                self._clear(stamp_ns, f'automatic re-arm after {p.auto_rearm_s:g} s sound '
                                      f'and upright')

        if self.latched:
            target, step_max = 0.0, self._stop_step_a
        else:
            lim = self._limit_a
            target = min(max(current_cmd_a, -lim), lim)
            step_max = self._step_a
        prev = self.current_a
        out = min(max(target, prev - step_max), prev + step_max)
        if upright and out < -p.max_upright_flexing_a:
            out = -p.max_upright_flexing_a
        self.current_a = out
        return out
