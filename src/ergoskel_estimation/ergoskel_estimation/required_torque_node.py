"""required_torque: the hip torque to supply, the spring's share, the motor's setpoint, and BCF.

    /estimation/hd (PointStamped) ──┬─> /estimation/required_torque (WrenchStamped, torque.x)
    /exo/joint_states (JointState) ─┘   /control/spring_torque, /control/torque_command
                                        /estimation/bcf (WrenchStamped, force.z)
    /motor/joint_state (JointState) ──> /estimation/bcf_assisted (WrenchStamped, force.z)
"""

from geometry_msgs.msg import PointStamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from ergoskel_common import contract as C
from ergoskel_common.ros_io import STREAM_QOS, joint_values, stamp_ns, subscribe, wrench
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin
from ergoskel_common.sync import Joiner

from . import required_torque as rt
from .bcf import bcf_n


class RequiredTorqueNode(Node):

    def __init__(self):
        super().__init__('required_torque')
        self.params = StageParameters(self, rt.TorqueParams)
        self.inputs = Joiner(exact=('hd',), hold=('angles',))
        self.assisted = Joiner(exact=('sample', 'motor'))  # this node's sample + delivered torque
        pub = lambda topic: self.create_publisher(WrenchStamped, topic, STREAM_QOS)  # noqa: E731
        self.body_pub, self.spring_pub = pub(C.REQUIRED_TORQUE), pub(C.SPRING_TORQUE)
        self.command_pub, self.bcf_pub = pub(C.TORQUE_COMMAND), pub(C.BCF)
        self.bcf_assisted_pub = pub(C.BCF_ASSISTED)
        subscribe(self, PointStamped, C.HD, self.on_hd)
        subscribe(self, JointState, C.JOINT_STATES, self.on_joints)
        subscribe(self, JointState, C.MOTOR_JOINT, self.on_motor)

    def on_hd(self, msgs):
        for m in msgs:
            self.compute(self.inputs.add('hd', stamp_ns(m), m.point.y))

    def on_joints(self, msgs):
        for m in msgs:
            self.compute(self.inputs.add('angles', stamp_ns(m),
                                         tuple(joint_values(m, C.DEVICE_JOINTS)[0])))

    def on_motor(self, msgs):
        for m in msgs:
            self.relieve(self.assisted.add('motor', stamp_ns(m), m.effort[0]))

    def compute(self, samples):
        p = self.params.config
        for t, s in samples:
            hip, torso = s['angles']
            body = rt.body_torque_nm(torso, s['hd'], p)
            spring = rt.spring_torque_nm(hip, p)
            command = rt.command_torque_nm(body, spring, torso, p)
            self.body_pub.publish(wrench(t, C.HIP_FRAME, torque_x=body))
            self.spring_pub.publish(wrench(t, C.HIP_FRAME, torque_x=spring))
            self.command_pub.publish(wrench(t, C.HIP_FRAME, torque_x=command))
            args = (torso, s['hd'], p.body_mass_kg, p.height_m, p.load_mass_kg)
            self.bcf_pub.publish(wrench(t, C.L5S1_FRAME, force_z=bcf_n(*args)))
            self.relieve(self.assisted.add('sample', t, (args, spring)))

    def relieve(self, samples):
        for t, s in samples:
            args, spring = s['sample']
            device_nm = 2.0 * (spring + s['motor'])  # both sides of the device
            self.bcf_assisted_pub.publish(wrench(t, C.L5S1_FRAME,
                                                 force_z=bcf_n(*args, device_nm)))


def main(args=None):
    spin(RequiredTorqueNode, args=args)
