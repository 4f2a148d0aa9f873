"""pid: the torque loop's controller, torque error in, current command out.

    /control/torque_command (WrenchStamped) ───┬─> /control/current_command (Vector3Stamped:
    /motor/joint_state (JointState, effort) ───┤     x current A, y torque error N.m)
    /safety/motor_command (Vector3Stamped, x) ─┘

Sample k is computed once the motor has answered command k-1 (its delivered
torque) and the supervisor's current for k-1 is in (the integrator tracks
what the drive really got), so the loop runs in the replay's order whatever
the topic timing (see ergoskel_common.sync).
"""

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from ergoskel_common import contract as C
from ergoskel_common.ros_io import STREAM_QOS, stamp_ns, vector
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin
from ergoskel_common.sync import Joiner, LoopGate

from .pid import Pid, PidParams


class PidNode(Node):

    def __init__(self):
        super().__init__('pid')
        self.pid = Pid()
        self.params = StageParameters(self, PidParams, on_change=self.pid.set_params)
        self.pid.set_params(self.params.config)
        self.gate = LoopGate()
        self.answer = Joiner(exact=('torque', 'applied'))  # the motor's and the supervisor's
        self.current_pub = self.create_publisher(Vector3Stamped, C.CURRENT_COMMAND, STREAM_QOS)
        self.create_subscription(WrenchStamped, C.TORQUE_COMMAND, self.on_setpoint, STREAM_QOS)
        self.create_subscription(JointState, C.MOTOR_JOINT, lambda m: self.on_answer(
            'torque', m, m.effort[0]), STREAM_QOS)
        self.create_subscription(Vector3Stamped, C.SAFETY_COMMAND, lambda m: self.on_answer(
            'applied', m, m.vector.x), STREAM_QOS)

    def on_setpoint(self, msg):
        self.act(self.gate.setpoint(stamp_ns(msg), msg.wrench.torque.x))

    def on_answer(self, key, msg, value):
        for t, s in self.answer.add(key, stamp_ns(msg), value):
            self.act(self.gate.measurement(t, (s['torque'], s['applied'])))

    def act(self, samples):
        for t, setpoint_nm, answer in samples:
            measured_nm, applied_a = (0.0, None) if answer is None else answer
            current_a = self.pid.step(setpoint_nm, measured_nm, applied_a)
            self.current_pub.publish(vector(t, C.HIP_FRAME, x=current_a,
                                            y=setpoint_nm - measured_nm))


def main(args=None):
    spin(PidNode, args)
