"""The PID node under real rclpy: the closed-loop order, live gains, refused gains."""

import time

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: node tests need the real rclpy')

from geometry_msgs.msg import Vector3Stamped, WrenchStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from ergoskel_common import contract as C  # noqa: E402
from ergoskel_common.ros_io import joint_state, stamp_ns, vector, wrench  # noqa: E402
from ergoskel_common.ros_lifecycle import bring_up  # noqa: E402
from ergoskel_common.ros_testing import Probe  # noqa: E402
from ergoskel_control.pid import Pid  # noqa: E402
from ergoskel_control.pid_node import PidNode  # noqa: E402


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def measured(t, tau):
    return joint_state(t, C.HIP_FRAME, ('right_hip',), [0.0], [0.0], [tau])


def test_pid_node_waits_for_the_answer_to_its_last_command(ros):
    node = PidNode()
    bring_up([node])
    probe = Probe(node, {C.CURRENT_COMMAND: Vector3Stamped},
                  {C.TORQUE_COMMAND: WrenchStamped, C.MOTOR_JOINT: JointState,
                   C.SAFETY_COMMAND: Vector3Stamped})

    def answer(t, tau, applied_a):
        probe.publish(C.SAFETY_COMMAND, vector(t, C.HIP_FRAME, x=applied_a))
        probe.spin_until(lambda: t in node.applied)  # topics keep no order between them
        probe.publish(C.MOTOR_JOINT, measured(t, tau))

    try:
        twin = Pid()
        for t in (10, 11, 12):
            probe.publish(C.TORQUE_COMMAND, wrench(t, C.HIP_FRAME, torque_x=20.0))
        first = probe.wait_for(C.CURRENT_COMMAND, 1)
        probe.spin_until(lambda: True)
        assert len(first) == 1 and first[0].vector.x == twin.step(20.0, 0.0)
        answer(10, 13.0, first[0].vector.x)               # passed through unchanged
        out = probe.wait_for(C.CURRENT_COMMAND, 2)
        assert stamp_ns(out[1]) == 11
        assert out[1].vector.x == twin.step(20.0, 13.0, first[0].vector.x)
        assert out[1].vector.y == 7.0

        refused = node.set_parameters([Parameter('kp', value=-0.5)])
        assert not refused[0].successful
        ro = node.set_parameters([Parameter('sample_period_s', value=0.002)])
        assert not ro[0].successful
        assert node.set_parameters([Parameter('ki', value=10.0)])[0].successful
        twin.set_params({'ki': 10.0})
        answer(11, 18.0, 0.0)                              # the supervisor held it at 0 A
        out = probe.wait_for(C.CURRENT_COMMAND, 3)
        assert stamp_ns(out[2]) == 12 and out[2].vector.x == twin.step(20.0, 18.0, 0.0)
    finally:
        probe.close()


def test_pid_node_waits_no_longer_than_loop_max_wait_samples(ros):
    node = PidNode()
    bring_up([node])
    probe = Probe(node, {C.CURRENT_COMMAND: Vector3Stamped},
                  {C.TORQUE_COMMAND: WrenchStamped, C.MOTOR_JOINT: JointState,
                   C.SAFETY_COMMAND: Vector3Stamped})
    try:
        wait = node.params.config.loop_max_wait_samples
        assert wait >= 1
        for t in range(wait + 3):  # the motor never answers
            probe.publish(C.TORQUE_COMMAND, wrench(t, C.HIP_FRAME, torque_x=20.0))
        probe.wait_for(C.CURRENT_COMMAND, 3)
        end = time.monotonic() + 0.3
        probe.spin_until(lambda: time.monotonic() > end)  # and nothing more comes
        # The first, then one for each setpoint past the bound, each on the newest answer.
        assert [stamp_ns(m) for m in probe.got[C.CURRENT_COMMAND]] == [0, 1, 2]
        assert node.gate.late == 2
    finally:
        probe.close()


def test_pid_node_answers_zero_until_active_and_starts_from_a_clean_integrator(ros):
    node = PidNode()
    probe = Probe(node, {C.CURRENT_COMMAND: Vector3Stamped},
                  {C.TORQUE_COMMAND: WrenchStamped, C.MOTOR_JOINT: JointState})
    try:
        twin = Pid()
        for t in range(3):  # unconfigured, then inactive: each sample answered with 0 A
            probe.publish(C.TORQUE_COMMAND, wrench(t, C.HIP_FRAME, torque_x=20.0))
            assert probe.wait_for(C.CURRENT_COMMAND, t + 1)[t].vector.x == 0.0
            probe.publish(C.MOTOR_JOINT, measured(t, 0.0))
            if t == 0:
                node.trigger_configure()
        node.trigger_activate()
        probe.publish(C.TORQUE_COMMAND, wrench(3, C.HIP_FRAME, torque_x=20.0))
        out = probe.wait_for(C.CURRENT_COMMAND, 4)[3]
        assert out.vector.x == twin.step(20.0, 0.0) != 0.0  # as a fresh PID's first step
        node.trigger_deactivate()
        probe.publish(C.MOTOR_JOINT, measured(3, 0.0))
        probe.publish(C.TORQUE_COMMAND, wrench(4, C.HIP_FRAME, torque_x=20.0))
        assert probe.wait_for(C.CURRENT_COMMAND, 5)[4].vector.x == 0.0
        node.trigger_activate()  # the integrator of samples 3 and before is gone
        probe.publish(C.MOTOR_JOINT, measured(4, 0.0))
        probe.publish(C.TORQUE_COMMAND, wrench(5, C.HIP_FRAME, torque_x=20.0))
        assert probe.wait_for(C.CURRENT_COMMAND, 6)[5].vector.x == Pid().step(20.0, 0.0)
    finally:
        probe.close()
