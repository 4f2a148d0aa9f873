"""pid: the torque loop's controller, torque error in, current command out.

    /control/torque_command (WrenchStamped) ───┬─> /control/current_command (Vector3Stamped:
    /motor/joint_state (JointState, effort) ───┤     x current A, y torque error N.m)
    /safety/motor_command (Vector3Stamped, x) ─┘

Sample k is computed once the motor has answered command k-1, so the loop
runs in the replay's order whatever the topic timing (see
ergoskel_common.sync), unless ``loop_max_wait_samples`` setpoints queue
behind it: then the loop is late and acts on the newest answer, so that its
lag stays bounded. The integrator tracks the current the supervisor really
let through for the command that answer belongs to.

A managed node (``ergoskel_common.ros_lifecycle``): until it is active it answers
each sample with zero current, and it starts from a clean integrator at each
activation.
"""

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from sensor_msgs.msg import JointState

from ergoskel_common import contract as C
from ergoskel_common.ros_io import StampedPublisher, stamp_ns, subscribe
from ergoskel_common.ros_lifecycle import ManagedNode
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin
from ergoskel_common.sync import LoopGate

from .pid import Pid, PidParams


class PidNode(ManagedNode):

    NODE_NAME = 'pid'  # contract.NODES

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.pid = Pid()
        self.params = StageParameters(self, PidParams, on_change=self.pid.set_params)
        self.pid.set_params(self.params.config)
        self.gate = LoopGate(self.params.config.loop_max_wait_samples)
        self.applied = {}  # stamp -> the current the supervisor let through (the latest 100)
        self.current_out = StampedPublisher(self, Vector3Stamped, C.CURRENT_COMMAND, C.HIP_FRAME)
        # The supervisor's current before the motor's answer: at a wake-up that finds both,
        # the executor serves them in the order they were made.
        subscribe(self, Vector3Stamped, C.SAFETY_COMMAND, self.on_applied)
        subscribe(self, JointState, C.MOTOR_JOINT, self.on_measured)
        subscribe(self, WrenchStamped, C.TORQUE_COMMAND, self.on_setpoints)

    def activated(self):
        self.pid.reset()  # no integrator from before: it would kick at the first sample

    def on_setpoints(self, msgs):
        for m in msgs:
            self.act(self.gate.setpoint(stamp_ns(m), m.wrench.torque.x))

    def on_measured(self, msgs):
        for m in msgs:
            t = stamp_ns(m)
            self.act(self.gate.measurement(t, (t, m.effort[0])))

    def on_applied(self, msgs):
        for m in msgs:
            self.applied[stamp_ns(m)] = m.vector.x
            if len(self.applied) > 100:  # oldest first: dicts keep the order stamps came in
                del self.applied[next(iter(self.applied))]

    def act(self, samples):
        for t, setpoint_nm, answer in samples:
            # The loop waits for the motor only. The supervisor's current for k-1 has
            # nearly always come in by now; if not, the integrator skips one tracking
            # step. While the command goes through unchanged tracking adds exactly 0,
            # so the order these arrive in never changes a normal run.
            answered_t, measured_nm = (None, 0.0) if answer is None else answer
            current_a = 0.0
            if self.active:
                current_a = self.pid.step(setpoint_nm, measured_nm, self.applied.get(answered_t))
            v = self.current_out.msg.vector
            v.x, v.y = float(current_a), float(setpoint_nm - measured_nm)
            self.current_out.publish(t)


def main(args=None):
    spin(PidNode, args=args)
