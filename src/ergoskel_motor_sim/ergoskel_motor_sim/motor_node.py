"""motor: the geared DC motor strapped to the hip, and its drive, one step per command.

    /safety/motor_command (Vector3Stamped: ──> /motor/joint_state (JointState: hip angle,
      x current A, y hip velocity rad/s,          speed, delivered torque)
      z hip flexion rad)                      ──> /motor/electrical (Vector3Stamped: x current A,
                                                    y voltage V, z motor speed rad/s)

Only the safety supervisor commands the drive; its command carries the hip
motion the simulated plant follows, so the plant steps on every command,
the supervisor's watchdog ramps included.

A managed node (``ergoskel_common.ros_lifecycle``): unconfigured or inactive the
motor gets zero current, and the hip still moves it; when it stops following, its
current ramps from the last command to zero over ``stop_ramp_s`` (``StopRamp``),
one command at a time, as a drive's does.
"""

from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import JointState

from ergoskel_common import contract as C
from ergoskel_common.ros_io import StampedPublisher, stamp_ns, subscribe
from ergoskel_common.ros_lifecycle import ManagedNode
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin

from .dc_motor import DcMotor, MotorParams, StopRamp


class MotorNode(ManagedNode):

    NODE_NAME = 'motor'  # contract.NODES

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = StageParameters(self, MotorParams, on_change=self.on_params)
        self.motor = DcMotor(self.params.config)
        self.ramp = StopRamp(self.params.config)
        self.last_a = 0.0  # the current last applied
        self.joint_out = StampedPublisher(self, JointState, C.MOTOR_JOINT, C.HIP_FRAME)
        self.joint_out.msg.name = [C.MOTOR_JOINT_NAME]
        self.electrical_out = StampedPublisher(self, Vector3Stamped, C.MOTOR_ELECTRICAL,
                                               C.HIP_FRAME)
        subscribe(self, Vector3Stamped, C.SAFETY_COMMAND, self.on_commands)

    def stopped(self, why):
        self.ramp.start(self.last_a)

    def on_params(self, params):
        self.motor.set_params(params)

    def on_commands(self, msgs):
        for m in msgs:
            t = stamp_ns(m)
            current_a, hip_rate, hip = m.vector.x, m.vector.y, m.vector.z
            applied = self.last_a = current_a if self.active else self.ramp.next()
            out = self.motor.step(applied, hip_rate)
            j = self.joint_out.msg
            j.position, j.velocity, j.effort = [hip], [hip_rate], [float(out.joint_torque_nm)]
            self.joint_out.publish(t)
            e = self.electrical_out.msg.vector
            e.x, e.y, e.z = (float(out.current_a), float(out.voltage_v),
                             float(out.motor_speed_rad_s))
            self.electrical_out.publish(t)


def main(args=None):
    spin(MotorNode, args=args)
