"""The node graph in one process: every stage, in topic order, over a whole trial.

The memoryless stages (insole, COP, HD, required torque, BCF) are the same
numpy functions the ROS nodes call per message, called here once on whole
arrays; the closed loop (PID, safety supervisor, motor) is stepped sample by
sample with the same classes the nodes use. The loop order is the live graph's:

    sample k:  e[k] = tau*[k] - tau_meas[k-1]           (tau_meas[-1] = 0)
               i*[k] = PID(e[k], tracking i[k-1])
               i[k]  = supervisor(i*[k], the readings of k, the drive's answer to k-1)
               motor applies i[k] for one period -> tau_meas[k], current, voltage, speed

so the measured torque the controller sees lags its command by one sample,
as it does over topics.

The sample clock is the insole's: one tick per insole message, in stamp
order. The device angles are sampled by zero-order hold (the latest joint
state stamped at or before the tick; ticks before the first one are
skipped). Where the insole falls silent for more than a sample, the
supervisor's watchdog goes on ticking at the sample period, as its timer
does in the live graph, until the current is zero; the controller does not
step on those ticks, having no new setpoint. Messages that arrive stamped
before their predecessor, repeated stamps and clock jumps are faults the
supervisor sees at the tick they are noticed.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ergoskel_common.param_file import declared_type_error, load_nodes
from ergoskel_common.params import ParamError, build, infos
from ergoskel_common.refusal import quote
from ergoskel_control.pid import Pid, PidParams
from ergoskel_control.safety import Fault, FrozenRun, SafetyParams, Supervisor, frozen_flags, \
    reading_faults
from ergoskel_estimation import bcf, dynamics, hd, required_torque as rt
from ergoskel_motor_sim.dc_motor import DcMotor, MotorParams
from ergoskel_sensing import cop, insole
from ergoskel_view.markers import ViewParams

from . import topics as T
from .align import held, held_index, in_stamp_order

# ROS node name -> the parameter class of its stage.
NODE_PARAMS = {'insole': insole.InsoleParams, 'cop': cop.CopParams, 'hd': hd.HdParams,
               'required_torque': rt.TorqueParams, 'pid': PidParams, 'safety': SafetyParams,
               'motor': MotorParams, 'view': ViewParams}
MEMORYLESS = ('insole', 'cop', 'hd', 'required_torque')


@dataclasses.dataclass(frozen=True)
class GraphParams:
    insole: insole.InsoleParams = insole.InsoleParams()
    cop: cop.CopParams = cop.CopParams()
    hd: hd.HdParams = hd.HdParams()
    required_torque: rt.TorqueParams = rt.TorqueParams()
    pid: PidParams = PidParams()
    safety: SafetyParams = SafetyParams()
    motor: MotorParams = MotorParams()
    view: ViewParams = ViewParams()
    # The parameter file these came from and the ``node.name``s it sets, so that a run that
    # must replace one of them can say so; not compared: equal values make equal runs.
    source: str | None = dataclasses.field(default=None, compare=False)
    given: frozenset = dataclasses.field(default=frozenset(), compare=False)

    @classmethod
    def from_yaml(cls, path: str | Path | None) -> GraphParams:
        """Parameters from a ROS 2 parameter file, read as the nodes read it; nodes it does not
        name keep their defaults."""
        if path is None:
            return cls()
        configs, given = load_nodes(path, NODE_PARAMS)
        return cls(**configs, source=str(path), given=given)

    def with_sample_period(self, dt_s: float) -> GraphParams:
        return dataclasses.replace(
            self, pid=build(PidParams, {'sample_period_s': dt_s}, self.pid),
            safety=build(SafetyParams, {'sample_period_s': dt_s}, self.safety),
            motor=build(MotorParams, {'sample_period_s': dt_s}, self.motor))

    def updated(self, node: str, values: dict) -> GraphParams:
        """These parameters with ``node``'s ``values`` changed, as a live ``ros2 param set``.

        Refuses (:class:`ParamError`) unknown nodes, read-only parameters, and a value
        of another ROS type than the declared one, as the node would (an integer for a
        double: ``ros2 param set /pid kp 10`` is refused, ``10.0`` is not).
        """
        if node not in NODE_PARAMS:
            raise ParamError(f'unknown node {quote(node)}; known: {", ".join(NODE_PARAMS)}')
        declared = {i.name: i for i in infos(NODE_PARAMS[node])}
        for name, value in values.items():
            refused = name in declared and declared_type_error(declared[name], value)
            if refused:
                raise ParamError(f'/{node}: {refused}')
        ro = sorted(name for name, i in declared.items() if i.read_only and name in values)
        if ro:
            raise ParamError(f'{node}: {", ".join(ro)} cannot change while running (read-only)')
        return dataclasses.replace(self, **{node: build(NODE_PARAMS[node], values,
                                                        getattr(self, node))})


@dataclasses.dataclass(frozen=True)
class Scheduled:
    """What happens at a stamp during a run: a parameter change, an e-stop, a re-arm, or a
    drive's fault."""

    stamp_ns: int
    kind: str               # 'param' | 'estop' | 'rearm' | 'drive'
    node: str = ''
    values: tuple = ()      # ((name, value), ...) for 'param'; (fault,) for 'drive'


def _in_stamp_order(cols: dict) -> tuple[dict, np.ndarray]:
    """A topic's messages sorted by stamp, repeats dropped; and the stamps at which a
    message was noticed to arrive out of order (stamped at or before one already seen)."""
    t = cols['stamp_ns']
    seen = np.maximum.accumulate(t)
    late = np.zeros(t.size, dtype=bool)
    late[1:] = t[1:] <= seen[:-1]
    return in_stamp_order(cols), seen[:-1][late[1:]]


def sample_clock(t_ns: np.ndarray, period_ns: int, max_fill: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Tick stamps over insole stamps ``t_ns`` (sorted, unique), with watchdog ticks in gaps.

    Returns the ticks, the insole sample each holds (its own, or the last
    before a gap), whether the tick is that sample's own (not a watchdog
    tick), and a flag per tick for a clock fault: the sample came sooner than
    half a period after the last, or after a gap longer than ``max_fill``
    watchdog ticks could cover.
    """
    n = t_ns.size
    if n == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z, np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)
    gaps = np.diff(t_ns)
    fill = np.zeros(n, dtype=np.int64)
    fill[:-1] = np.clip(np.rint(gaps / period_ns).astype(np.int64) - 1, 0, max_fill)
    src = np.repeat(np.arange(n), fill + 1)
    group_start = np.repeat(np.cumsum(fill + 1) - (fill + 1), fill + 1)
    offset = np.arange(src.size) - group_start
    ticks = t_ns[src] + offset * period_ns
    jump = np.zeros(n, dtype=bool)
    jump[1:] = (gaps < period_ns // 2) | (gaps > (fill[:-1] + 1.5) * period_ns)
    real = offset == 0
    return ticks, src, real, jump[src] & real


def estimate(voltage: np.ndarray, theta: np.ndarray, alpha: np.ndarray, p: GraphParams
             ) -> dict[str, np.ndarray]:
    """The memoryless stages on whole arrays: insole to HD and the spring torque."""
    with np.errstate(invalid='ignore', over='ignore'):  # NaN in, NaN out, zero command
        return _estimate(voltage, theta, alpha, p)


def _estimate(voltage, theta, alpha, p):
    forces, saturated = insole.sensor_forces(voltage, p.insole)
    total = insole.total_force(forces, p.insole)
    cop_m = cop.cop_x(forces, p.cop)
    return {'force_n': forces, 'saturated': saturated, 'total_force_n': total, 'cop_m': cop_m,
            'hd_m': hd.hd_m(total, cop_m, theta, p.hd),
            'spring_torque_nm': rt.spring_torque_nm(alpha, p.required_torque)}


def body_moment(sig: dict, ticks, real, theta, theta_dot, alpha, alpha_dot, segments,
                state: dynamics.BodyMoment | None = None) -> dict:
    """tau_1, the load and the L5/S1 moment, stepped on the sample ticks as the node does.

    The stage has state (the load, its filters), so it steps once per insole
    sample, through every parameter segment in turn; a watchdog tick holds its
    sample's values. ``state`` (default: a fresh one) is left as the last sample
    leaves it, for a caller that asks what the stage learnt (the standing weight).
    """
    n = ticks.size
    idx = np.flatnonzero(real)
    out = {}
    state = dynamics.BodyMoment() if state is None else state
    for (k0, p), (k1, _) in zip(segments, segments[1:] + [(n, None)]):
        i = idx[(idx >= k0) & (idx < k1)]
        part = dynamics.run(ticks[i], sig['total_force_n'][i], theta[i], theta_dot[i],
                            alpha[i], alpha_dot[i], sig['hd_m'][i], p.required_torque, state)
        for key, v in part.items():
            out.setdefault(key, np.full(n, np.nan))[i] = v
    own = np.maximum.accumulate(np.where(real, np.arange(n), 0))  # the tick's real sample
    return {key: v[own] for key, v in out.items()}


def run(inputs: dict, params: GraphParams, schedule: tuple[Scheduled, ...] = (),
        plant_joints: dict | None = None, motor=None) -> dict:
    """Every signal of the graph, one value per tick, from the decoded input topics.

    ``schedule`` changes parameters, stops or re-arms at given stamps.
    ``plant_joints`` is the joint-state topic that moves the simulated motor
    (default: the one the graph reads); a fault-injection run passes the
    clean one, since a broken encoder does not change how the hip moves.
    ``motor`` is what the loop drives: anything with ``DcMotor``'s ``step`` and
    ``set_params`` (``ergoskel_drive.plant.DrivePlant``: a CiA 402 drive over CAN);
    default ``DcMotor(params.motor)``.
    """
    volts, late_v = _in_stamp_order(inputs[T.INSOLE_VOLTAGE.name])
    joints, late_j = _in_stamp_order(inputs[T.JOINT_STATES.name])
    plant = joints if plant_joints is None else _in_stamp_order(plant_joints)[0]
    sp = params.safety
    period_ns = int(round(params.pid.sample_period_s * 1e9))
    max_fill = int(math.ceil(sp.zero_within_s / params.pid.sample_period_s)) + 10
    ticks, src, real, jump = sample_clock(volts['stamp_ns'], period_ns, max_fill)
    jt = joints['stamp_ns']
    ji = held_index(jt, ticks)
    keep = ji >= 0
    ticks, src, real, jump, ji = ticks[keep], src[keep], real[keep], jump[keep], ji[keep]

    voltage = np.column_stack([volts[f'voltage{i}'][src] for i in range(T.SENSOR_COUNT)])
    theta = joints['torso_flexion_rad'][ji]
    alpha = joints['hip_flexion_rad'][ji]
    alpha_dot = joints['hip_velocity_rad_s'][ji]
    theta_dot = joints['torso_velocity_rad_s'][ji]
    plant_rate = (held(plant['stamp_ns'], plant['hip_velocity_rad_s'], ticks)
                  if plant['stamp_ns'].size else np.zeros(0))

    # The memoryless stages, piecewise where the schedule changes their parameters.
    schedule = tuple(sorted(schedule, key=lambda e: e.stamp_ns))
    at = np.searchsorted(ticks, [e.stamp_ns for e in schedule], side='left')
    n = ticks.size
    segments, p_seg = [(0, params)], params
    for k, ev in zip(at.tolist(), schedule):
        if ev.kind == 'param' and ev.node in MEMORYLESS:
            p_seg = p_seg.updated(ev.node, dict(ev.values))
            segments.append((k, p_seg))
    sig = {}
    for (k0, p), (k1, _) in zip(segments, segments[1:] + [(n, None)]):
        part = estimate(voltage[k0:k1], theta[k0:k1], alpha[k0:k1], p)
        for key, v in part.items():
            if key not in sig:
                sig[key] = np.empty((n, *v.shape[1:]), dtype=v.dtype)
            sig[key][k0:k1] = v
    sig.update(body_moment(sig, ticks, real, theta, theta_dot, alpha, alpha_dot, segments))
    command = np.empty(n)
    for (k0, p), (k1, _) in zip(segments, segments[1:] + [(n, None)]):
        with np.errstate(invalid='ignore', over='ignore'):  # NaN in, zero command
            command[k0:k1] = rt.command_torque_nm(sig['body_torque_nm'][k0:k1],
                                                  sig['spring_torque_nm'][k0:k1], theta[k0:k1],
                                                  p.required_torque)
    sig['command_torque_nm'] = command
    forces = sig['force_n']

    # What the supervisor sees in the readings, for every tick at once.
    frozen = frozen_flags(np.column_stack([volts[f'voltage{i}'] for i in
                                           range(T.SENSOR_COUNT)]), sp, FrozenRun())[src]
    faults = reading_faults(
        sp, voltage_v=voltage, force_n=forces, saturated=sig['saturated'],
        total_force_n=sig['total_force_n'], cop_m=sig['cop_m'], torso_rad=theta, hip_rad=alpha,
        hip_rate_rad_s=alpha_dot, insole_age_s=(ticks - volts['stamp_ns'][src]) * 1e-9,
        joints_age_s=(ticks - jt[ji]) * 1e-9, frozen=frozen)
    faults |= np.where(jump, int(Fault.CLOCK_JUMP), 0)
    for late in (late_v, late_j):
        hit = np.searchsorted(ticks, late, side='left')
        faults[hit[hit < n]] |= int(Fault.OUT_OF_ORDER)

    current_cmd = np.empty(n)
    err = np.empty(n)
    safe = np.empty(n)
    state = np.empty(n)
    seen = np.empty(n, dtype=np.int64)
    measured = np.empty(n)
    current = np.empty(n)
    voltage_out = np.empty(n)
    speed = np.empty(n)
    pid, sup = Pid(params.pid), Supervisor(sp)
    motor = DcMotor(params.motor) if motor is None else motor
    p_loop = params
    pid_step, sup_step, motor_step = pid.step, sup.step, motor.step
    reports = hasattr(motor, 'fault')  # a drive says when it has failed; the model never does
    drive_fault = 0  # Fault.DRIVE once the drive has reported one, for the next sample
    tau_meas = i_cmd = i_meas = v_meas = w_meas = 0.0
    i_applied = None  # what the drive got at the last tick: the PID's integrator tracks it
    todo = [(k, ev) for k, ev in zip(at.tolist(), schedule) if ev.node not in MEMORYLESS]
    next_k = todo[0][0] if todo else n
    for k, (t, is_real, tau_star, torso, hip_rate, f) in enumerate(zip(
            ticks.tolist(), real.tolist(), command.tolist(), theta.tolist(),
            plant_rate.tolist(), faults.tolist())):
        while k >= next_k:
            _, ev = todo.pop(0)
            next_k = todo[0][0] if todo else n
            if ev.kind == 'estop':
                sup.estop(t)
            elif ev.kind == 'rearm':
                sup.rearm(t)
            elif ev.kind == 'drive':
                motor.inject(*ev.values)
            else:
                p_loop = p_loop.updated(ev.node, dict(ev.values))
                # Safety parameters are all read-only: updated() refuses them.
                {'pid': pid.set_params, 'motor': motor.set_params}[ev.node](
                    getattr(p_loop, ev.node))
        if is_real:
            err[k] = tau_star - tau_meas
            i_cmd = pid_step(tau_star, tau_meas, i_applied)
        else:
            err[k] = math.nan
        current_cmd[k] = i_cmd
        i_safe = i_applied = safe[k] = sup_step(t, i_cmd, f | drive_fault, torso, i_meas,
                                                v_meas, w_meas)
        state[k], seen[k] = sup.state, sup.last_faults
        out = motor_step(i_safe, hip_rate)
        tau_meas = measured[k] = out.joint_torque_nm
        i_meas = current[k] = out.current_a
        v_meas = voltage_out[k] = out.voltage_v
        w_meas = speed[k] = out.motor_speed_rad_s
        if reports:
            drive_fault = 0 if motor.fault is None else int(Fault.DRIVE)

    spring = sig['spring_torque_nm']
    device_moment = 2.0 * (spring + measured)  # both sides of the device
    tq = params.required_torque
    args = (theta, sig['hd_m'], tq.body_mass_kg, tq.height_m, sig['load_kg'])
    with np.errstate(invalid='ignore', over='ignore'):
        sig['bcf_n'] = bcf.bcf_n(*args)
        sig['bcf_assisted_n'] = bcf.bcf_n(*args, device_moment)
    sig.update({
        'stamp_ns': ticks, 'real': real, 'voltage_v': voltage,
        'torso_flexion_rad': theta, 'hip_flexion_rad': alpha, 'hip_velocity_rad_s': alpha_dot,
        'plant_hip_velocity_rad_s': plant_rate,
        'current_cmd_a': current_cmd, 'torque_error_nm': err, 'safe_current_a': safe,
        'safety_state': state, 'fault_bits': seen, 'joint_torque_nm': measured,
        'current_a': current, 'voltage_v_motor': voltage_out, 'motor_speed_rad_s': speed,
        'safety_events': list(sup.events),
    })
    return sig


def output_streams(sig: dict, params: GraphParams
                   ) -> list[tuple[T.Topic, dict, np.ndarray | None]]:
    """The graph's output topics: (topic, signal columns, ticks it publishes on or None = all).

    What the sensing, estimation and control nodes publish exists on sample
    ticks only; the supervisor's command and the motor's answer on every tick.
    """
    n = sig['stamp_ns'].size
    real = None if bool(np.all(sig['real'])) else sig['real']
    sx = params.cop.sensor_x_m
    forces = {f'force{i}': sig['force_n'][:, i] for i in range(T.SENSOR_COUNT)}
    forces.update({f'saturated{i}': sig['saturated'][:, i].astype(float)
                   for i in range(T.SENSOR_COUNT)})
    forces.update({f'x{i}': np.full(n, sx[i]) for i in range(T.SENSOR_COUNT)})

    def pick(topic, mask, **rename):
        return topic, {s: sig[rename.get(s, s)] for s in topic.fields}, mask

    return [
        (T.INSOLE_FORCES, forces, real),
        pick(T.INSOLE_COP, real), pick(T.INSOLE_LOAD, real), pick(T.HD, real),
        pick(T.REQUIRED_TORQUE, real), pick(T.SPRING_TORQUE, real),
        pick(T.TORQUE_COMMAND, real), pick(T.CURRENT_COMMAND, real),
        pick(T.SAFETY_COMMAND, None), pick(T.MOTOR_JOINT, None),
        pick(T.MOTOR_ELECTRICAL, None, voltage_v='voltage_v_motor'),
        pick(T.BCF, real), pick(T.BCF_ASSISTED, real), pick(T.LOAD, real),
    ]
