"""The drive as the graph's plant: command a current, get the motor's sample, over CANopen.

:class:`DrivePlant` has the shape of ``ergoskel_motor_sim.dc_motor.DcMotor``
(``step(current_a, hip_velocity_rad_s)`` returns a ``MotorSample``), so the replay
and the drive node run the same loop through a CiA 402 drive as through the motor
model. With ``simulated`` on, the drive is :class:`SimulatedDrive` on a network of
its own on the same bus (python-can's virtual bus delivers between networks, not
to the sender), stepping the same DC-motor model.

A faulted drive answers with no current (or not at all): the sample is then the
motor at rest, zero current and torque, and :attr:`fault` says why.
"""

from __future__ import annotations

import math
import time

import canopen

from ergoskel_motor_sim.dc_motor import MotorParams, MotorSample, StopRamp

from .drive import Answer, Drive, DriveFault, DriveParams
from .sim_drive import SimulatedDrive

IDLE = MotorSample(current_a=0.0, voltage_v=0.0, motor_speed_rad_s=0.0, joint_torque_nm=0.0)

# How far the graph through the drive may be from the graph through the motor model, per
# output signal (topic, field), in the signal's unit; every other signal is equal (1e-9).
# All of it is the EDS's integer scaling, at most two of its steps:
# - target torque 0x6071 in 1/1000 of the rated 463 mN.m: 4.0 mA of current, 27.8 mN.m at
#   the hip (x 60); the PID's next current and its torque error follow it;
# - current actual in 1/1000 of the rated 4 A (4 mA), speed in mrad/s, voltage in mV;
# - the assisted BCF takes the delivered torque x 2 over the trunk's lever;
# - the drive node publishes the hip as the drive's encoder reads it: 16384 increments a
#   motor turn through the 60:1 gear (6.4 urad), speed in mrad/s at the motor.
# Measured on bags/stoop_10kg (7800 samples): current 4.9 mA, torque 27 mN.m, voltage
# 88 mV, speed 0.5 mrad/s, assisted BCF 0.31 N.
TOLERANCE = {
    ('/control/current_command', 'current_cmd_a'): 0.01,
    ('/control/current_command', 'torque_error_nm'): 0.06,
    ('/safety/motor_command', 'safe_current_a'): 0.01,
    ('/motor/joint_state', 'joint_torque_nm'): 0.06,
    ('/motor/joint_state', 'hip_flexion_rad'): 1e-5,
    ('/motor/joint_state', 'hip_velocity_rad_s'): 1e-4,
    ('/motor/electrical', 'current_a'): 0.01,
    ('/motor/electrical', 'voltage_v'): 0.2,
    ('/motor/electrical', 'motor_speed_rad_s'): 0.002,
    ('/estimation/bcf_assisted', 'bcf_assisted_n'): 1.0,
}


def replay_params(**overrides) -> DriveParams:
    """The simulated drive for ``ergoskel replay --drive canopen``, which runs the loop as
    fast as it can, not at the bag's rate: its deadlines (heartbeat, RPDO, SYNC window)
    would time the machine's pauses, not the loop, so they are loose (1 s, 1 s, 0.5 s)."""
    return DriveParams(**{'heartbeat_timeout_s': 1.0, 'rpdo_timeout_s': 1.0,
                          'sync_window_s': 0.5, **overrides})


def replay_plant(motor: MotorParams) -> DrivePlant:
    """The drive and its simulator as a replay's motor (``graph.run``'s ``motor``, made by
    ``replay_signals`` once the bag's sample period is known)."""
    return DrivePlant(replay_params(), motor)


class DrivePlant:
    """One drive, configured and enabled: the motor stepped one SYNC per :meth:`step`."""

    def __init__(self, params: DriveParams, motor: MotorParams | None = None) -> None:
        """``motor``: the motor the drive runs (its torque constant and gear ratio), and the
        whole model a simulated drive steps."""
        motor = motor or MotorParams()
        refusal = params.check()
        if refusal is not None:
            raise ValueError(f'drive: {refusal}')
        self.params = params
        self.sim = None
        self._sim_network = None
        if params.simulated:
            net = self._sim_network = canopen.Network()
            net.connect(interface=params.interface, channel=params.channel)
            self.sim = SimulatedDrive(net, params.node_id, motor)
        self.drive = Drive(params, motor)
        self.answer: Answer | None = None  # the drive's last answer
        self._enable = False  # enable at the next step
        self._last = (0.0, 0.0, 0.0)  # the last step's current A, hip rate rad/s, hip rad

    @property
    def fault(self) -> DriveFault | None:
        """The first fault since the drive was enabled, or None."""
        return self.drive.fault

    @property
    def faults(self) -> list[DriveFault]:
        """Every fault the drive reported, in order."""
        return self.drive.faults

    def configure(self) -> None:
        """Find and configure the drive (raises :class:`DriveFault`)."""
        self.drive.configure()

    def activate(self) -> None:
        """Enable the drive at the next :meth:`step`, not now: its RPDO deadline runs from
        the first command, and a loop that is not commanding yet must not trip it."""
        self._enable = True

    def set_params(self, motor: MotorParams) -> None:
        """New motor parameters. Only the simulated motor has any that change while running
        (its supply and acceleration filter); a real drive's are its own."""
        self.drive.motor = motor
        if self.sim is not None:
            self.sim.motor.set_params(motor)

    def inject(self, fault: str) -> None:
        """Make the simulated drive fail (``sim_drive.FAULTS``); a real one cannot be told."""
        if self.sim is None:
            raise ValueError(f'drive fault {fault!r}: only the simulated drive takes them')
        self.sim.inject(fault)

    def step(self, current_cmd_a: float, hip_velocity_rad_s: float,
             hip_rad: float = 0.0) -> MotorSample:
        """Command ``current_cmd_a`` (A) for one sample while the hip is at ``hip_rad`` and
        moves at ``hip_velocity_rad_s`` (rad/s): the wearer's motion, which reaches a
        simulated drive only (a real one reads its encoder)."""
        self._last = (current_cmd_a, hip_velocity_rad_s, hip_rad)
        if self.sim is not None:
            self.sim.move(hip_rad if math.isfinite(hip_rad) else 0.0,
                          hip_velocity_rad_s if math.isfinite(hip_velocity_rad_s) else 0.0)
        if self._enable:
            self._enable = False
            try:
                self.drive.enable()
            except DriveFault:
                pass  # kept in self.fault: the cycle below commands zero
        answer = self.answer = self.drive.cycle(current_cmd_a)
        if answer is None:
            return IDLE
        return MotorSample(current_a=answer.current_a, voltage_v=answer.voltage_v,
                           motor_speed_rad_s=answer.motor_speed_rad_s,
                           joint_torque_nm=answer.joint_torque_nm)

    def deactivate(self) -> None:
        """Ramp the current from its last command to zero over the motor's ``stop_ramp_s``
        (``StopRamp``), one sample at a time, then switch the power stage off; the drive
        stays configured."""
        self._enable = False
        current_a, rate, hip = self._last
        ramp = StopRamp(self.drive.motor)
        ramp.start(current_a)
        if self.drive.fault is None and ramp.from_a != 0.0:
            while (i := ramp.next()) != 0.0:
                self.step(i, rate, hip)
                time.sleep(self.drive.motor.sample_period_s)  # the drive's samples are real time
        self.drive.disable()
        self._last = (0.0, rate, hip)

    def close(self) -> None:
        """Stop, then off the bus (the simulated drive too)."""
        self.drive.disable()
        self.drive.close()
        if self.sim is not None:
            self.sim.close()
            self._sim_network.disconnect()
            self.sim = None

    def __enter__(self) -> DrivePlant:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
