"""The node graph in one process: every stage, in topic order, over a whole trial.

The memoryless stages (insole, COP, HD, required torque, BCF) are the same
numpy functions the ROS nodes call per message, called here once on whole
arrays; the closed loop (PID and motor) is stepped sample by sample with the
same classes the nodes use. The loop order is the live graph's:

    sample k:  e[k] = tau*[k] - tau_meas[k-1]           (tau_meas[-1] = 0)
               i*[k] = PID(e[k])
               motor applies i*[k] for one period -> tau_meas[k], i[k], V[k]

so the measured torque the controller sees lags its command by one sample,
as it does over topics. The device angles are sampled by zero-order hold: at
each insole sample, the latest joint state stamped at or before it; samples
before the first joint state are skipped.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ergoskel_common.params import ParamError, build, load_yaml
from ergoskel_control.pid import Pid, PidParams
from ergoskel_estimation import bcf, hd, required_torque as rt
from ergoskel_motor_sim.dc_motor import DcMotor, MotorParams
from ergoskel_sensing import cop, insole

from . import topics as T

# ROS node name -> the parameter class of its stage.
NODE_PARAMS = {'insole': insole.InsoleParams, 'cop': cop.CopParams, 'hd': hd.HdParams,
               'required_torque': rt.TorqueParams, 'pid': PidParams, 'motor': MotorParams}


@dataclasses.dataclass(frozen=True)
class GraphParams:
    insole: insole.InsoleParams = insole.InsoleParams()
    cop: cop.CopParams = cop.CopParams()
    hd: hd.HdParams = hd.HdParams()
    required_torque: rt.TorqueParams = rt.TorqueParams()
    pid: PidParams = PidParams()
    motor: MotorParams = MotorParams()

    @classmethod
    def from_yaml(cls, path: str | Path | None) -> GraphParams:
        """Parameters from a ROS 2 parameter file; nodes it does not name keep defaults."""
        if path is None:
            return cls()
        doc = load_yaml(path)
        unknown = sorted(set(doc) - set(NODE_PARAMS))
        if unknown:
            raise ParamError(f'{path}: unknown node(s) {", ".join(unknown)}; '
                             f'known: {", ".join(NODE_PARAMS)}')
        try:
            return cls(**{node: build(klass, doc.get(node)) for node, klass in
                          NODE_PARAMS.items()})
        except ParamError as exc:
            raise ParamError(f'{path}: {exc}') from exc

    def with_sample_period(self, dt_s: float) -> GraphParams:
        return dataclasses.replace(
            self, pid=build(PidParams, {'sample_period_s': dt_s}, self.pid),
            motor=build(MotorParams, {'sample_period_s': dt_s}, self.motor))


def align(inputs: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample stamps (the insole's), the insole rows and the joint-state rows used."""
    v_t = inputs[T.INSOLE_VOLTAGE.name]['stamp_ns']
    j_t = inputs[T.JOINT_STATES.name]['stamp_ns']
    order = np.argsort(j_t, kind='stable')
    idx = np.searchsorted(j_t[order], v_t, side='right') - 1
    keep = idx >= 0
    return v_t[keep], np.nonzero(keep)[0], order[idx[keep]]


def run(inputs: dict, params: GraphParams) -> dict[str, np.ndarray]:
    """Every signal of the graph, one value per sample, from the decoded input topics."""
    stamps, vi, ji = align(inputs)
    volts = inputs[T.INSOLE_VOLTAGE.name]
    joints = inputs[T.JOINT_STATES.name]
    voltage = np.column_stack([volts[f'voltage{i}'][vi] for i in range(T.SENSOR_COUNT)])
    theta = joints['torso_flexion_rad'][ji]
    alpha = joints['hip_flexion_rad'][ji]
    alpha_dot = joints['hip_velocity_rad_s'][ji]

    forces, saturated = insole.sensor_forces(voltage, params.insole)
    total = insole.total_force(forces, params.insole)
    cop_m = cop.cop_x(forces, params.cop)
    hd_m = hd.hd_m(total, cop_m, theta, params.hd)
    tq = params.required_torque
    body = rt.body_torque_nm(theta, hd_m, tq)
    spring = rt.spring_torque_nm(alpha, tq)
    command = rt.command_torque_nm(body, spring, theta, tq)

    n = stamps.size
    current_cmd = np.empty(n)
    err = np.empty(n)
    measured = np.empty(n)
    current = np.empty(n)
    voltage_out = np.empty(n)
    speed = np.empty(n)
    pid, motor = Pid(params.pid), DcMotor(params.motor)
    pid_step, motor_step = pid.step, motor.step
    tau_meas = 0.0
    for k, (tau_star, hip_rate) in enumerate(zip(command.tolist(), alpha_dot.tolist())):
        err[k] = tau_star - tau_meas
        i_cmd = current_cmd[k] = pid_step(tau_star, tau_meas)
        out = motor_step(i_cmd, hip_rate)
        tau_meas = measured[k] = out.joint_torque_nm
        current[k], voltage_out[k], speed[k] = out.current_a, out.voltage_v, out.motor_speed_rad_s

    device_moment = 2.0 * (spring + measured)  # both sides of the device
    args = (theta, hd_m, tq.body_mass_kg, tq.height_m, tq.load_mass_kg)
    return {
        'stamp_ns': stamps, 'voltage_v': voltage, 'force_n': forces, 'saturated': saturated,
        'total_force_n': total, 'cop_m': cop_m, 'hd_m': hd_m,
        'torso_flexion_rad': theta, 'hip_flexion_rad': alpha, 'hip_velocity_rad_s': alpha_dot,
        'body_torque_nm': body, 'spring_torque_nm': spring, 'command_torque_nm': command,
        'current_cmd_a': current_cmd, 'torque_error_nm': err, 'joint_torque_nm': measured,
        'current_a': current, 'voltage_v_motor': voltage_out, 'motor_speed_rad_s': speed,
        'bcf_n': bcf.bcf_n(*args), 'bcf_assisted_n': bcf.bcf_n(*args, device_moment),
    }


def output_streams(sig: dict, params: GraphParams) -> list[tuple[T.Topic, dict]]:
    """The graph's output topics with their signal columns."""
    n = sig['stamp_ns'].size
    sx = params.cop.sensor_x_m
    forces = {f'force{i}': sig['force_n'][:, i] for i in range(T.SENSOR_COUNT)}
    forces.update({f'saturated{i}': sig['saturated'][:, i].astype(float)
                   for i in range(T.SENSOR_COUNT)})
    forces.update({f'x{i}': np.full(n, sx[i]) for i in range(T.SENSOR_COUNT)})
    pick = lambda topic, **rename: (topic, {s: sig[rename.get(s, s)] for s in topic.fields})
    return [
        (T.INSOLE_FORCES, forces),
        pick(T.INSOLE_COP), pick(T.INSOLE_LOAD), pick(T.HD), pick(T.REQUIRED_TORQUE),
        pick(T.SPRING_TORQUE), pick(T.TORQUE_COMMAND), pick(T.CURRENT_COMMAND),
        pick(T.MOTOR_JOINT), pick(T.MOTOR_ELECTRICAL, voltage_v='voltage_v_motor'),
        pick(T.BCF), pick(T.BCF_ASSISTED),
    ]
