"""motor: the geared DC motor strapped to the hip, and its drive, one step per command.

    /control/current_command (Vector3Stamped, x) ─┬─> /motor/joint_state (JointState: hip
    /exo/joint_states (JointState, hip velocity) ─┘     angle, speed, delivered torque)
                                                      /motor/electrical (Vector3Stamped:
                                                        x current A, y voltage V, z speed rad/s)
"""

import rclpy
from geometry_msgs.msg import Vector3Stamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState

from ergoskel_common import contract as C
from ergoskel_common.ros_io import STREAM_QOS, joint_state, joint_values, stamp_ns, vector
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.sync import Joiner

from .dc_motor import DcMotor, MotorParams


class MotorNode(Node):

    def __init__(self):
        super().__init__('motor')
        self.params = StageParameters(self, MotorParams, on_change=self.on_params)
        self.motor = DcMotor(self.params.config)
        self.joiner = Joiner(exact=('current',), hold=('hip',))
        self.joint_pub = self.create_publisher(JointState, C.MOTOR_JOINT, STREAM_QOS)
        self.electrical_pub = self.create_publisher(Vector3Stamped, C.MOTOR_ELECTRICAL,
                                                    STREAM_QOS)
        self.create_subscription(Vector3Stamped, C.CURRENT_COMMAND, self.on_command, STREAM_QOS)
        self.create_subscription(JointState, C.JOINT_STATES, self.on_joints, STREAM_QOS)

    def on_params(self, params):
        self.motor.set_params(params)

    def on_command(self, msg):
        self.step(self.joiner.add('current', stamp_ns(msg), msg.vector.x))

    def on_joints(self, msg):
        (hip, _), (hip_rate, _) = joint_values(msg, C.DEVICE_JOINTS)
        self.step(self.joiner.add('hip', stamp_ns(msg), (hip, hip_rate)))

    def step(self, samples):
        for t, s in samples:
            hip, hip_rate = s['hip']
            out = self.motor.step(s['current'], hip_rate)
            self.joint_pub.publish(joint_state(t, C.HIP_FRAME, (C.MOTOR_JOINT_NAME,), [hip],
                                               [hip_rate], [out.joint_torque_nm]))
            self.electrical_pub.publish(vector(t, C.HIP_FRAME, x=out.current_a,
                                               y=out.voltage_v, z=out.motor_speed_rad_s))


def main(args=None):
    rclpy.init(args=args)
    node = MotorNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
