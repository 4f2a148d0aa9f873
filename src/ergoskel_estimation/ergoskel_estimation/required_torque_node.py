"""required_torque: the hip torque to supply, the spring's share, the motor's setpoint, and BCF.

    /estimation/hd (PointStamped) ─────┬─> /estimation/required_torque (WrenchStamped, torque.x)
    /insole/right/load (WrenchStamped) ┤   /control/spring_torque, /control/torque_command
    /exo/joint_states (JointState) ────┘   /estimation/bcf (WrenchStamped, force.z)
                                           /estimation/load (Vector3Stamped: kg, state, m/s^2)
    /motor/joint_state (JointState) ──> /estimation/bcf_assisted (WrenchStamped, force.z)
"""

from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from ergoskel_common import contract as C
from ergoskel_common.ros_io import StampedPublisher, joint_values, stamp_ns, subscribe
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin
from ergoskel_common.sync import Joiner

from . import required_torque as rt
from .bcf import bcf_n
from .dynamics import BodyMoment

UNANSWERED_MAX = 1000  # samples awaiting the motor's answer: a second at 1 kHz


class RequiredTorqueNode(Node):

    NODE_NAME = 'required_torque'  # contract.NODES

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = StageParameters(self, rt.TorqueParams)
        self.inputs = Joiner(exact=('hd', 'force'), hold=('angles',))
        self.body = BodyMoment()  # the load and its filters: state across samples
        # Samples whose delivered torque is still to come: stamp -> (BCF arguments, spring).
        self.unanswered = {}
        def out(topic, frame):
            return StampedPublisher(self, WrenchStamped, topic, frame)
        self.body_out = out(C.REQUIRED_TORQUE, C.HIP_FRAME)
        self.spring_out = out(C.SPRING_TORQUE, C.HIP_FRAME)
        self.command_out = out(C.TORQUE_COMMAND, C.HIP_FRAME)
        self.bcf_out = out(C.BCF, C.L5S1_FRAME)
        self.bcf_assisted_out = out(C.BCF_ASSISTED, C.L5S1_FRAME)
        self.load_out = StampedPublisher(self, Vector3Stamped, C.LOAD, C.L5S1_FRAME)
        subscribe(self, PointStamped, C.HD, self.on_hd)
        subscribe(self, WrenchStamped, C.INSOLE_LOAD, self.on_force)
        subscribe(self, JointState, C.JOINT_STATES, self.on_joints)
        subscribe(self, JointState, C.MOTOR_JOINT, self.on_motor)

    def on_hd(self, msgs):
        for m in msgs:
            self.compute(self.inputs.add('hd', stamp_ns(m), m.point.y))

    def on_force(self, msgs):
        for m in msgs:
            self.compute(self.inputs.add('force', stamp_ns(m), m.wrench.force.z))

    def on_joints(self, msgs):
        for m in msgs:
            pos, vel = joint_values(m, C.DEVICE_JOINTS)
            self.compute(self.inputs.add('angles', stamp_ns(m), (*pos, *vel)))

    def on_motor(self, msgs):
        for m in msgs:
            self.relieve(stamp_ns(m), m.effort[0])

    def compute(self, samples):
        p = self.params.config
        for t, s in samples:
            hip, torso, hip_rate, torso_rate = s['angles']
            est = self.body.step(t, s['force'], torso, torso_rate, hip, hip_rate, s['hd'], p)
            body = est.body_torque_nm
            spring = rt.spring_torque_nm(hip, p)
            command = rt.command_torque_nm(body, spring, torso, p)
            args = (torso, s['hd'], p.body_mass_kg, p.height_m, est.load_kg)
            self.unanswered[t] = (args, spring)  # before the command goes out to be answered
            if len(self.unanswered) > UNANSWERED_MAX:  # oldest first, as dicts keep them
                del self.unanswered[next(iter(self.unanswered))]
            for out, torque_nm in ((self.body_out, body), (self.spring_out, spring),
                                   (self.command_out, command)):
                out.msg.wrench.torque.x = float(torque_nm)
                out.publish(t)
            v = self.load_out.msg.vector
            v.x, v.y, v.z = float(est.load_kg), float(est.load_state), float(est.load_acc_z)
            self.load_out.publish(t)
            self.bcf_out.msg.wrench.force.z = float(bcf_n(*args))
            self.bcf_out.publish(t)

    def relieve(self, t, delivered_nm):
        """BCF with the device's moment, once the motor has answered sample ``t``. The
        supervisor's watchdog ticks, off the sample grid, are no sample's answer: skipped."""
        sample = self.unanswered.pop(t, None)
        if sample is None:
            return
        # The motor answers in stamp order: older samples will never be answered now.
        while self.unanswered and next(iter(self.unanswered)) < t:
            del self.unanswered[next(iter(self.unanswered))]
        args, spring = sample
        device_nm = 2.0 * (spring + delivered_nm)  # both sides of the device
        self.bcf_assisted_out.msg.wrench.force.z = float(bcf_n(*args, device_nm))
        self.bcf_assisted_out.publish(t)


def main(args=None):
    spin(RequiredTorqueNode, args=args)
