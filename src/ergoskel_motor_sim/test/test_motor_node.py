"""The motor node under real rclpy: the plant's numbers, at the stamp of the command."""

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: node tests need the real rclpy')

from geometry_msgs.msg import Vector3Stamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from ergoskel_common import contract as C  # noqa: E402
from ergoskel_common.ros_io import stamp_ns, vector  # noqa: E402
from ergoskel_common.ros_lifecycle import bring_up  # noqa: E402
from ergoskel_common.ros_testing import Probe  # noqa: E402
from ergoskel_motor_sim.dc_motor import DcMotor  # noqa: E402
from ergoskel_motor_sim.motor_node import MotorNode  # noqa: E402


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def test_motor_node(ros):
    node = MotorNode()
    probe = Probe(node, {C.MOTOR_JOINT: JointState, C.MOTOR_ELECTRICAL: Vector3Stamped},
                  {C.SAFETY_COMMAND: Vector3Stamped})
    try:
        twin = DcMotor()
        # unconfigured: zero current, the hip still moving the motor; then active, and
        # inactive again: ramping from 3 A to zero over stop_ramp_s (50 samples)
        steps = [(2.0, 0.3, 0.5, 0.0), (3.0, 0.31, 0.6, 3.0), (3.0, 0.32, 0.6, 3.0 * 49 / 50)]
        for t, (i_cmd, hip, rate, applied) in enumerate(steps):
            if t == 1:
                bring_up([node])
            if t == 2:
                node.trigger_deactivate()
            probe.publish(C.SAFETY_COMMAND, vector(t, C.HIP_FRAME, x=i_cmd, y=rate, z=hip))
            js = probe.wait_for(C.MOTOR_JOINT, t + 1)[t]
            el = probe.wait_for(C.MOTOR_ELECTRICAL, t + 1)[t]
            want = twin.step(applied, rate)
            assert stamp_ns(js) == stamp_ns(el) == t
            assert (js.position[0], js.velocity[0], js.effort[0]) == (hip, rate,
                                                                     want.joint_torque_nm)
            assert (el.vector.x, el.vector.y, el.vector.z) == (
                want.current_a, want.voltage_v, want.motor_speed_rad_s)
        assert node.set_parameters([Parameter('supply_voltage_v', value=24.0)])[0].successful
        assert node.motor.params.supply_voltage_v == 24.0
        assert not node.set_parameters([Parameter('gear_ratio', value=30.0)])[0].successful
        assert not node.set_parameters([Parameter('supply_voltage_v', value=0.0)])[0].successful
    finally:
        probe.close()
