"""The safety node under real rclpy: the supervisor's numbers, its watchdog, e-stop and re-arm."""

import time

import numpy as np
import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: node tests need the real rclpy')

from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState, PointCloud2  # noqa: E402
from std_msgs.msg import Bool  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from ergoskel_common import contract as C  # noqa: E402
from ergoskel_common.ros_io import cloud, joint_state, point, stamp_ns, vector, wrench  # noqa
from ergoskel_common.ros_lifecycle import bring_up  # noqa: E402
from ergoskel_common.ros_testing import Probe  # noqa: E402
from ergoskel_control.safety import Fault, SafetyParams  # noqa: E402
from ergoskel_control.safety_node import SafetyNode  # noqa: E402

MS = 1_000_000
X = (0.035, 0.115, 0.175, 0.235)


STALE_S = 0.3  # the watchdog's timeout here: a loaded test machine may pause 20 ms


@pytest.fixture
def ros():
    rclpy.init(args=['--ros-args', '-p', f'stale_timeout_s:={STALE_S}'])
    yield
    rclpy.shutdown()


@pytest.fixture
def rig(ros):
    node = SafetyNode()
    bring_up([node])
    probe = Probe(node, {C.SAFETY_COMMAND: Vector3Stamped, C.DIAGNOSTICS: DiagnosticArray},
                  {C.CURRENT_COMMAND: Vector3Stamped, C.INSOLE_VOLTAGE: PointCloud2,
                   C.INSOLE_FORCES: PointCloud2, C.INSOLE_LOAD: WrenchStamped,
                   C.INSOLE_COP: PointStamped, C.JOINT_STATES: JointState,
                   C.MOTOR_ELECTRICAL: Vector3Stamped, C.ESTOP: Bool,
                   C.DIAGNOSTICS: DiagnosticArray})
    yield node, probe
    probe.close()


def sample(probe, k, current_a, torso=0.6, volts=1.0, hip_rate=1.0, saturated=0.0):
    t = k * MS
    v = np.full(4, volts) + 0.001 * k  # a live sensor is never bit-identical twice
    probe.publish(C.JOINT_STATES, joint_state(t, C.HIP_FRAME, C.DEVICE_JOINTS, [0.7, torso],
                                              [hip_rate, 0.0]))
    zeros = np.zeros(4)
    probe.publish(C.INSOLE_VOLTAGE, cloud(t, C.INSOLE_FRAME, C.VOLTAGE_POINT_FIELDS,
                                          np.column_stack([X, zeros, zeros, v])))
    probe.publish(C.INSOLE_FORCES, cloud(t, C.INSOLE_FRAME, C.FORCE_POINT_FIELDS,
                                         np.column_stack([X, zeros, zeros, 70.0 * v,
                                                          np.full(4, saturated)])))
    probe.publish(C.INSOLE_LOAD, wrench(t, C.INSOLE_FRAME, force_z=440.0))
    probe.publish(C.INSOLE_COP, point(t, C.INSOLE_FRAME, x=0.12))
    probe.publish(C.CURRENT_COMMAND, vector(t, C.HIP_FRAME, x=current_a))


def answer(probe, k, current_a):
    probe.publish(C.MOTOR_ELECTRICAL, vector(k * MS, C.HIP_FRAME, x=current_a, y=10.0, z=60.0))


def test_commands_pass_rate_limited_with_the_hip_motion(rig):
    node, probe = rig
    rate_step = SafetyParams().rate_a_per_s * 1e-3
    got = []
    for k in range(1, 4):
        sample(probe, k, 5.0)
        msg = probe.wait_for(C.SAFETY_COMMAND, k)[k - 1]
        got.append(msg.vector.x)
        assert stamp_ns(msg) == k * MS and msg.vector.y == 1.0 and msg.vector.z == 0.7
        answer(probe, k, msg.vector.x)
    np.testing.assert_allclose(got, [rate_step, 2 * rate_step, 3 * rate_step], rtol=1e-12)


def test_inactive_it_ramps_the_current_to_zero_and_follows_again_once_active(rig):
    node, probe = rig
    rate_step = SafetyParams().rate_a_per_s * 1e-3
    got = []

    def run(ks):
        for k in ks:
            sample(probe, k, 5.0)
            got.append(probe.wait_for(C.SAFETY_COMMAND, k)[k - 1].vector.x)
            answer(probe, k, got[-1])
    run(range(1, 4))
    node.trigger_deactivate()
    run(range(4, 8))
    np.testing.assert_allclose(got, [rate_step * k for k in (1, 2, 3, 2, 1, 0, 0)], atol=1e-12)
    assert not node.sup.latched  # no fault: activating again needs no re-arm
    node.trigger_activate()
    run(range(8, 10))
    np.testing.assert_allclose(got[7:], [rate_step, 2 * rate_step], rtol=1e-12)


def test_a_saturated_sensor_trips_and_says_so_on_diagnostics(rig):
    node, probe = rig
    sample(probe, 1, 5.0, volts=4.5, saturated=1.0)       # above the 4 V full scale
    assert probe.wait_for(C.SAFETY_COMMAND, 1)[0].vector.x == 0.0
    probe.spin_until(lambda: any(s.level == DiagnosticStatus.ERROR and 'saturated' in s.message
                                 for m in probe.got[C.DIAGNOSTICS] for s in m.status))


def test_a_drive_fault_on_diagnostics_trips_the_supervisor(rig):
    node, probe = rig
    sample(probe, 1, 5.0)
    assert probe.wait_for(C.SAFETY_COMMAND, 1)[0].vector.x > 0.0
    answer(probe, 1, 0.1)
    fault = DiagnosticStatus(level=DiagnosticStatus.ERROR, name=C.DRIVE_STATUS_NAME,
                             message='emcy: EMCY 0x2310 from drive node 2: over-current')
    probe.publish(C.DIAGNOSTICS, DiagnosticArray(status=[fault]))
    probe.spin_until(lambda: node.drive_fault)
    sample(probe, 2, 5.0)
    probe.wait_for(C.SAFETY_COMMAND, 2)
    assert node.sup.latched & Fault.DRIVE
    probe.spin_until(lambda: any(s.name == C.SAFETY_STATUS_NAME and 'motor drive' in s.message
                                 for m in probe.got[C.DIAGNOSTICS] for s in m.status))
    # The drive enabled again says OK: the fault bit clears, the trip stays latched.
    other = DiagnosticStatus(level=DiagnosticStatus.OK, name=C.DRIVE_STATUS_NAME,
                             message='active: the drive follows the supervisor')
    probe.publish(C.DIAGNOSTICS, DiagnosticArray(status=[other]))
    probe.spin_until(lambda: not node.drive_fault)
    assert node.sup.latched & Fault.DRIVE


def test_the_watchdog_ramps_to_zero_when_samples_stop(rig):
    node, probe = rig
    for k in range(1, 60):                                 # ramp up to about 10 A
        sample(probe, k, 20.0)
        answer(probe, k, probe.wait_for(C.SAFETY_COMMAND, k)[k - 1].vector.x)
    peak = probe.got[C.SAFETY_COMMAND][-1].vector.x
    assert peak > 10.0
    assert node.sup.params.stale_timeout_s == STALE_S
    p = SafetyParams()
    end = time.monotonic() + 2.0
    probe.spin_until(lambda: probe.got[C.SAFETY_COMMAND][-1].vector.x == 0.0, timeout_s=3.0)
    assert time.monotonic() < end
    cmds = probe.got[C.SAFETY_COMMAND][59:]
    stamps = [stamp_ns(m) for m in cmds]
    # One per period, half a period off the sample grid (a late sample never collides).
    assert stamps == list(range(59 * MS + MS // 2, 59 * MS + MS // 2 + len(cmds) * MS, MS))
    steps = -np.diff([peak] + [m.vector.x for m in cmds])
    assert np.all(steps <= p.stop_rate_a_per_s * 1e-3 + 1e-9)
    assert node.sup.latched and 'stale_input' in [
        kv.value for m in probe.got[C.DIAGNOSTICS] for s in m.status for kv in s.values
        if kv.key == 'faults']


def test_estop_latches_and_rearm_needs_an_upright_wearer(rig):
    node, probe = rig
    client = probe.probe.create_client(Trigger, C.REARM_SERVICE)
    assert client.wait_for_service(timeout_sec=5.0)

    def rearm():
        future = client.call_async(Trigger.Request())
        probe.spin_until(future.done)
        return future.result()

    sample(probe, 1, 2.0)
    answer(probe, 1, probe.wait_for(C.SAFETY_COMMAND, 1)[0].vector.x)
    probe.publish(C.ESTOP, Bool(data=True))
    probe.spin_until(lambda: node.sup.latched)
    sample(probe, 2, 2.0)
    assert probe.wait_for(C.SAFETY_COMMAND, 2)[1].vector.x < probe.got[C.SAFETY_COMMAND][0].vector.x
    answer(probe, 2, 0.0)
    result = rearm()
    assert not result.success and 'upright' in result.message
    sample(probe, 3, 0.0, torso=0.0)
    probe.wait_for(C.SAFETY_COMMAND, 3)
    result = rearm()
    assert result.success and node.sup.state == 0


def test_safety_limits_are_read_only(rig):
    node, _ = rig
    assert not node.set_parameters([Parameter('max_current_a', value=50.0)])[0].successful
    assert node.sup.params.max_current_a == 12.0


def test_on_a_bag_clock_a_sample_before_the_first_tick_is_not_stale():
    """Under use_sim_time the node clock reads 0 until the first /clock message, and a
    played bag's samples can come before it. The silence after such a sample counts from
    when the clock is first seen running, not from 0 (which made a bag's time since the
    epoch look like silence and tripped the split layout at start-up)."""
    from rosgraph_msgs.msg import Clock
    rclpy.init(args=['--ros-args', '-p', f'stale_timeout_s:={STALE_S}',
                     '-p', 'use_sim_time:=true'])
    node = SafetyNode()
    bring_up([node])
    probe = Probe(node, {C.SAFETY_COMMAND: Vector3Stamped},
                  {C.CURRENT_COMMAND: Vector3Stamped, C.INSOLE_VOLTAGE: PointCloud2,
                   C.INSOLE_FORCES: PointCloud2, C.INSOLE_LOAD: WrenchStamped,
                   C.INSOLE_COP: PointStamped, C.JOINT_STATES: JointState,
                   C.MOTOR_ELECTRICAL: Vector3Stamped, '/clock': Clock})

    def tick(t_s):  # the bag's clock, and a moment for the node's timers to see it
        probe.publish('/clock', Clock(clock=Time(sec=int(t_s), nanosec=int(t_s % 1 * 1e9))))
        end = time.monotonic() + 0.2
        while time.monotonic() < end:
            probe.executor.spin_once(timeout_sec=0.01)
    try:
        sample(probe, 1, 5.0)
        assert len(probe.wait_for(C.SAFETY_COMMAND, 1)) == 1
        assert node.get_clock().now().nanoseconds == 0  # no tick yet
        t0 = 1.7e9  # a bag recorded in 2023
        for dt in (0.0, 0.1, 0.2, 0.25):  # within the 0.3 s timeout of the first tick
            tick(t0 + dt)
        assert len(probe.got[C.SAFETY_COMMAND]) == 1 and not node.sup.latched
        tick(t0 + 0.5)  # now it has been silent too long: the watchdog ramps to zero
        probe.spin_until(lambda: len(probe.got[C.SAFETY_COMMAND]) > 1)
        assert node.sup.latched & Fault.STALE_INPUT
    finally:
        probe.close()
        rclpy.shutdown()
