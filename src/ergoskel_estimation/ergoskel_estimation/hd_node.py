"""hd: the load's horizontal distance from L5/S1, from insole force, COP and torso angle (Eq. 9).

    /insole/right/load (WrenchStamped) ─┐
    /insole/right/cop (PointStamped)  ──┼─> /estimation/hd (PointStamped, point.y)
    /exo/joint_states (JointState)  ────┘   torso angle held from the latest state
"""

from geometry_msgs.msg import PointStamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from ergoskel_common import contract as C
from ergoskel_common.ros_io import StampedPublisher, joint_values, stamp_ns, subscribe
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin
from ergoskel_common.sync import Joiner

from .hd import HdParams, hd_m


class HdNode(Node):

    NODE_NAME = 'hd'  # contract.NODES

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = StageParameters(self, HdParams)
        self.joiner = Joiner(exact=('load', 'cop'), hold=('torso',))
        self.hd_out = StampedPublisher(self, PointStamped, C.HD, C.L5S1_FRAME)
        subscribe(self, WrenchStamped, C.INSOLE_LOAD, self.on_load)
        subscribe(self, PointStamped, C.INSOLE_COP, self.on_cop)
        subscribe(self, JointState, C.JOINT_STATES, self.on_joints)

    def on_load(self, msgs):
        for m in msgs:
            self.publish(self.joiner.add('load', stamp_ns(m), m.wrench.force.z))

    def on_cop(self, msgs):
        for m in msgs:
            self.publish(self.joiner.add('cop', stamp_ns(m), m.point.x))

    def on_joints(self, msgs):
        for m in msgs:
            (_, torso), _ = joint_values(m, C.DEVICE_JOINTS)
            self.publish(self.joiner.add('torso', stamp_ns(m), torso))

    def publish(self, samples):
        for t, s in samples:
            self.hd_out.msg.point.y = float(hd_m(s['load'], s['cop'], s['torso'],
                                                  self.params.config))
            self.hd_out.publish(t)


def main(args=None):
    spin(HdNode, args=args)
