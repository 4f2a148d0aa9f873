"""Geared DC motor strapped to the hip, with its current-mode drive (BRIEF stage 8, Table 1).

The motor is worn: its shaft turns with the hip through the gear, so its
speed is imposed by the wearer, omega_m = -N * d(alpha)/dt (alpha hip
flexion; positive motor torque extends the hip, so flexing the hip back-drives
the motor). What is left free is the armature current. The textbook model

    L di/dt = V - R i - Ke omega_m
    J domega_m/dt = Kt i - b omega_m - tau_load

then has one state, i, with V and omega_m as inputs, and the mechanical line
solved for the torque the motor hands to the gear, tau_load = Kt i - b
omega_m - J domega_m/dt. The joint torque is N tau_load (an ideal gear).
That state-space model is discretised exactly (zero-order hold) with
python-control.

Table 1 units, as read here: Kt = Ke = 0.1157 N.m/A = V.s/rad (SI, per the
brief). J = 13.41 and b = 0.33 are taken in the catalogue units of such
motors, oz.in^2 and oz.in/krpm: J = 2.453e-4 kg.m^2 and b = 2.225e-5
N.m.s/rad. Read as SI (13.41 kg.m^2, 0.33 N.m.s/rad) they would be a flywheel
and a brake: at a 1 rad/s hip speed through a 60:1 gear, b alone would eat
20 N.m at the motor, ten times its stall torque.

The drive closes a current loop once per sample with back-EMF feedforward,
V = R i* + Ke omega_m + K (i* - i), clipped to +-supply. K is the deadbeat
gain of the discretised electrical pole, so an unsaturated drive reaches the
commanded current in one sample.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import control
import numpy as np

from ergoskel_common.params import param

OZ_IN2_KG_M2 = 0.0283495 * 0.0254 ** 2
OZ_IN_PER_KRPM_NM_S = 0.0283495 * 9.80665 * 0.0254 / (1000.0 * 2.0 * math.pi / 60.0)


@dataclasses.dataclass(frozen=True)
class MotorParams:
    """Motor, gear and drive (ROS node name ``motor``)."""

    inductance_h: float = param(0.0137, unit='H', low=1e-6, high=1.0, read_only=True,
                                doc='armature inductance L (seed Table 1)')
    resistance_ohm: float = param(1.28, unit='ohm', low=1e-3, high=100.0, read_only=True,
                                  doc='armature resistance R (seed Table 1)')
    kt_nm_per_a: float = param(0.1157, unit='N.m/A', low=1e-4, high=10.0, read_only=True,
                               doc='torque constant Kt (seed Table 1, read as SI)')
    ke_v_s_per_rad: float = param(0.1157, unit='V.s/rad', low=1e-4, high=10.0, read_only=True,
                                  doc='back-EMF constant Ke (seed Table 1, read as SI)')
    rotor_inertia_kg_m2: float = param(
        13.41 * OZ_IN2_KG_M2, unit='kg.m^2', low=0.0, high=1.0, read_only=True,
        doc='rotor inertia J (seed Table 1: 13.41, read as oz.in^2)')
    damping_nm_s_per_rad: float = param(
        0.33 * OZ_IN_PER_KRPM_NM_S, unit='N.m.s/rad', low=0.0, high=1.0, read_only=True,
        doc='viscous friction b (seed Table 1: 0.33, read as oz.in/krpm)')
    gear_ratio: float = param(
        60.0, unit='1', low=1.0, high=500.0, read_only=True,
        doc='motor turns per hip turn; 60 puts the seed peak of 56 N.m at 8 A, as the seed drew')
    supply_voltage_v: float = param(48.0, unit='V', low=1.0, high=400.0,
                                    doc='drive supply; the terminal voltage is clipped to it')
    accel_filter_tau_s: float = param(
        0.01, unit='s', low=1e-4, high=1.0,
        doc='low-pass on the hip acceleration estimate used for the rotor inertia torque')
    sample_period_s: float = param(0.001, unit='s', low=1e-5, high=0.1, read_only=True,
                                   doc='simulation step (zero-order hold)')
    stop_ramp_s: float = param(
        0.05, unit='s', low=0.0, high=1.0, read_only=True,
        doc='deactivated, shut down or in error, the current ramps from its last command to '
            'zero over this long (0: at once); a drive then switches its power stage off')


def electrical_model(p: MotorParams) -> control.StateSpace:
    """Continuous model: state [i], inputs [V, omega_m, domega_m/dt], outputs [i, tau_load]."""
    L, R = p.inductance_h, p.resistance_ohm
    return control.ss([[-R / L]], [[1.0 / L, -p.ke_v_s_per_rad / L, 0.0]],
                      [[1.0], [p.kt_nm_per_a]],
                      [[0.0, 0.0, 0.0], [0.0, -p.damping_nm_s_per_rad, -p.rotor_inertia_kg_m2]])


@functools.lru_cache(maxsize=64)
def discrete_model(p: MotorParams) -> tuple[float, float, float]:
    """The electrical model held over one sample (zero-order hold): i' = a i + b_V V + b_w w.

    Kept per parameter set: every replay makes a motor, and scipy's LU inside c2d wakes
    OpenBLAS's threads, which then spin for up to a tenth of a second on the other core,
    the one the replay's figures need (sweep workers run one BLAS thread, see
    ergoskel_runtime.sweep).
    """
    sysd = control.c2d(electrical_model(p), p.sample_period_s, method='zoh')
    bv, bw, _ = (float(x) for x in np.ravel(sysd.B))
    return float(sysd.A[0, 0]), bv, bw


@dataclasses.dataclass
class MotorSample:
    """Plant outputs after one step."""

    current_a: float
    voltage_v: float
    motor_speed_rad_s: float
    joint_torque_nm: float


class StopRamp:
    """The current of a motor that has stopped following its commands: from the last one to
    zero over ``stop_ramp_s``, one sample at a time. A step to zero would not do: the
    current loop's L di/dt then spikes the voltage past the supervisor's limit (46 V from
    7 A in one 1 ms sample here), and the trip latches."""

    def __init__(self, params: MotorParams) -> None:
        self.steps = max(1, round(params.stop_ramp_s / params.sample_period_s))
        self.left = 0
        self.from_a = 0.0

    def start(self, last_current_a: float) -> None:
        self.from_a = last_current_a if math.isfinite(last_current_a) else 0.0
        self.left = self.steps

    def next(self) -> float:
        """The current of the next sample [A]: zero once the ramp has ended."""
        if self.left > 0:
            self.left -= 1
        return self.from_a * self.left / self.steps


class DcMotor:
    """The drive and the motor, stepped once per sample."""

    def __init__(self, params: MotorParams | None = None) -> None:
        self.set_params(params or MotorParams())
        self.reset()

    def set_params(self, params: MotorParams) -> None:
        self.params = params
        self._ad, self._bv, self._bw = discrete_model(params)
        self._deadbeat_ohm = self._ad / self._bv
        self._accel_a = math.exp(-params.sample_period_s / params.accel_filter_tau_s)

    def reset(self) -> None:
        self._i_a = 0.0
        self._w_prev = math.nan
        self._dw = 0.0

    def step(self, current_cmd_a: float, hip_velocity_rad_s: float) -> MotorSample:
        """Apply ``current_cmd_a`` for one sample while the hip moves at the given speed."""
        p = self.params
        n = p.gear_ratio
        w = -n * hip_velocity_rad_s
        if not math.isfinite(w):
            w = 0.0 if self._w_prev != self._w_prev else self._w_prev
        if not math.isfinite(current_cmd_a):
            current_cmd_a = 0.0
        if self._w_prev == self._w_prev:
            raw = (w - self._w_prev) / p.sample_period_s
            self._dw = self._accel_a * self._dw + (1.0 - self._accel_a) * raw
        self._w_prev = w
        i = self._i_a
        v = (p.resistance_ohm * current_cmd_a + p.ke_v_s_per_rad * w
             + self._deadbeat_ohm * (current_cmd_a - i))
        vmax = p.supply_voltage_v
        v = vmax if v > vmax else (-vmax if v < -vmax else v)
        i = self._ad * i + self._bv * v + self._bw * w
        self._i_a = i
        tau_load = p.kt_nm_per_a * i - p.damping_nm_s_per_rad * w - p.rotor_inertia_kg_m2 * self._dw
        return MotorSample(i, v, w, n * tau_load)
