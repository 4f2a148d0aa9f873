"""The torque loop linearised, as python-control systems, and its stability margins.

The loop the graph runs (ergoskel_runtime/graph.py): at sample k the PID
acts on e[k] = tau*[k] - tau_meas[k-1], the drive applies its current for one
period, and the motor's torque is measured at the end of it. Linearised
about a still hip (the hip speed is an input the wearer imposes, not part of
the loop) and an unsaturated drive:

* controller (ergoskel_control/pid.py, exactly as :meth:`Pid.step` discretises it):
  C(z) = Kp + Ki T / (z - 1) + Kd (z - 1) / ((tau_d + T) z - tau_d),
  the derivative acting on the measurement (same loop gain, no setpoint kick);
* plant (ergoskel_motor_sim/dc_motor.py): the zero-order-hold armature model
  of :func:`electrical_model`, closed by the drive's deadbeat current loop
  V = (R + K) i* - K i (back-EMF feedforward cancels with the hip still),
  times N Kt. It works out to N Kt / z: the current reaches its command in
  one sample, and that sample is the loop's one delay.

The margins are of the loop gain L = C P broken at the plant input.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import control
import numpy as np

from ergoskel_control.pid import PidParams
from ergoskel_motor_sim.dc_motor import MotorParams, electrical_model


def controller(p: PidParams) -> control.TransferFunction:
    """The PID from measured-torque error [N.m] to current command [A], discrete at its period."""
    dt = p.sample_period_s
    z = control.tf([1.0, 0.0], [1.0], dt)
    tf = p.derivative_filter_tau_s
    return p.kp + p.ki * dt / (z - 1) + p.kd * (z - 1) / ((tf + dt) * z - tf)


def plant(m: MotorParams) -> control.StateSpace:
    """Current command [A] to the joint torque the PID measures next [N.m], drive included."""
    sysd = control.c2d(electrical_model(m), m.sample_period_s, method='zoh')
    armature = sysd[0, 0]                   # terminal voltage -> current
    deadbeat_ohm = float(sysd.A[0, 0]) / float(sysd.B[0, 0])   # as DcMotor.set_params
    drive = (m.resistance_ohm + deadbeat_ohm) * control.feedback(armature, deadbeat_ohm)
    return m.gear_ratio * m.kt_nm_per_a * drive


def loop_gain(pid: PidParams, motor: MotorParams) -> control.TransferFunction:
    if not math.isclose(pid.sample_period_s, motor.sample_period_s):
        raise ValueError(f'PID period {pid.sample_period_s} s and motor period '
                         f'{motor.sample_period_s} s differ: no single discrete loop')
    return controller(pid) * control.ss2tf(plant(motor))


@dataclasses.dataclass(frozen=True)
class Margins:
    gain_margin_db: float       # inf: no phase crossover
    phase_margin_deg: float     # inf: no gain crossover
    largest_pole: float         # |z| of the closed loop's slowest pole; < 1 is stable

    @property
    def stable(self) -> bool:
        return self.largest_pole < 1.0

    def meets(self, min_phase_deg: float, min_gain_db: float) -> bool:
        return (self.stable and self.phase_margin_deg >= min_phase_deg
                and self.gain_margin_db >= min_gain_db)


def margins(pid: PidParams, motor: MotorParams) -> Margins:
    """Gain and phase margins of the linearised loop, and whether it is closed-loop stable."""
    loop = loop_gain(pid, motor)
    with warnings.catch_warnings():   # the integrator's pole at z = 1 divides by zero at w = 0
        warnings.simplefilter('ignore', RuntimeWarning)
        gm, pm, _, w_pc, _, _ = control.stability_margins(loop, returnall=True)
    # A crossover "at w = 0" is the integrator's infinite gain, not a margin.
    gains = [g for g, w in zip(np.atleast_1d(gm), np.atleast_1d(w_pc)) if w > 0.0]
    # The one-sample delay puts a phase crossover exactly at the Nyquist frequency
    # (z = -1, where L is real), at the edge of the range python-control searches.
    at_nyquist = complex(loop(-1.0))
    if at_nyquist.real < 0.0:
        gains.append(1.0 / abs(at_nyquist))
    gm_db = 20.0 * math.log10(min(gains)) if gains else math.inf
    pm_deg = float(np.min(pm)) if np.size(pm) else math.inf
    poles = control.poles(control.feedback(loop, 1))
    return Margins(gm_db, pm_deg, float(np.max(np.abs(poles))))
