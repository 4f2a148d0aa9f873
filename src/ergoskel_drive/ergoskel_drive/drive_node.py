"""drive: the hip's CiA 402 servo drive over CAN, where the motor node sits (a managed node).

    /safety/motor_command (Vector3Stamped: ──> RPDO 1 + SYNC ──> TPDO 1-3 ──> /motor/joint_state
      x current A, y hip velocity rad/s,                                    /motor/electrical
      z hip flexion rad)                                                    /diagnostics (faults)

The same topics as the motor node, so the PID, the supervisor, a recording and the
replay comparison do not change. Its lifecycle (``ros2 lifecycle set /drive ...``):

- configure: parameters checked, the drive found on the bus, its PDOs mapped
  (``ergoskel_drive.plant.DrivePlant``; with ``simulated`` the simulated drive on
  python-can's virtual bus in this process). A drive not found fails the transition,
  with the reason on /diagnostics.
- activate: the drive is enabled at the next command, and follows each one.
- deactivate, shutdown, error: the current ramps to zero over ``stop_ramp_s``, and
  the power stage is switched off.
- cleanup: the drive back to pre-operational, this node off the bus.

Configured but not active, each command is still one SYNC at zero torque, and the
drive's answer is published: the loop sees the motor as it is (no current), not
silence. A drive fault (lost heartbeat, EMCY, out of operation enabled, SYNC
overrun, quiet bus) is published on /diagnostics at once, and the drive then gets
zero torque until the node is activated again. A fault that comes while no command
does (the drive's own quick stop when the supervisor has died: no command within
its RPDO deadline) is published within a heartbeat period, from a timer.
"""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from ergoskel_common import contract as C
from ergoskel_common.ros_io import StampedPublisher, header, stamp_ns, subscribe
from ergoskel_common.ros_lifecycle import ManagedNode
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin
from ergoskel_motor_sim.dc_motor import MotorParams

from .drive import DriveFault, DriveParams
from .plant import DrivePlant

DIAGNOSTICS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class DriveNode(ManagedNode):

    NODE_NAME = 'drive'  # contract.DRIVE

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = StageParameters(self, DriveParams)
        self.motor_params = StageParameters(self, MotorParams, on_change=self.on_motor_params)
        # Made here, not at configure: a composed process wires its nodes' publishers to
        # each other when it starts (ros_executor.LocalDelivery).
        self.joint_out = StampedPublisher(self, JointState, C.MOTOR_JOINT, C.HIP_FRAME)
        self.joint_out.msg.name = [C.MOTOR_JOINT_NAME]
        self.electrical_out = StampedPublisher(self, Vector3Stamped, C.MOTOR_ELECTRICAL,
                                               C.HIP_FRAME)
        self.diag_pub = self.create_publisher(DiagnosticArray, C.DIAGNOSTICS, DIAGNOSTICS_QOS)
        subscribe(self, Vector3Stamped, C.SAFETY_COMMAND, self.on_commands)
        self.plant: DrivePlant | None = None
        self.reported = 0  # drive faults already on /diagnostics
        self.create_timer(self.params.config.heartbeat_period_s, self.on_quiet_faults)

    # --- lifecycle ---------------------------------------------------------------------------

    def on_configure(self, state) -> TransitionCallbackReturn:
        try:
            plant = DrivePlant(self.params.config, self.motor_params.config)
        except ValueError as e:
            return self.refuse(str(e))
        try:
            plant.configure()
        except DriveFault as e:
            plant.close()
            return self.refuse(f'{e.kind}: {e}')
        self.plant, self.reported = plant, 0
        self.report(DiagnosticStatus.OK, 'configured: drive found, PDOs mapped, torque zero')
        return TransitionCallbackReturn.SUCCESS

    def activated(self):
        self.plant.activate()
        self.report(DiagnosticStatus.OK, 'active: the drive follows the supervisor')

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self.close()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        done = super().on_shutdown(state)  # ramped down first (stopped), then off the bus
        self.close()
        return done

    def on_error(self, state) -> TransitionCallbackReturn:
        done = super().on_error(state)
        self.close()
        return done  # back to unconfigured

    def destroy_node(self):
        self.close()  # a process that ends leaves the drive off, not holding its torque
        super().destroy_node()

    def stopped(self, why: str) -> None:
        if self.plant is not None:
            self.plant.deactivate()
            self.report(DiagnosticStatus.WARN, f'{why}: current ramped to zero, power stage off')

    def close(self) -> None:
        self.active = False
        if self.plant is not None:
            self.plant.close()
            self.plant = None

    def refuse(self, reason: str) -> TransitionCallbackReturn:
        self.get_logger().error(f'configure refused: {reason}')
        self.report(DiagnosticStatus.ERROR, f'not configured: {reason}')
        return TransitionCallbackReturn.FAILURE

    # --- the loop ----------------------------------------------------------------------------

    def on_motor_params(self, params):
        if self.plant is not None:
            self.plant.set_params(params)

    def on_commands(self, msgs):
        plant = self.plant
        if plant is None:
            return  # unconfigured: no drive to command
        for m in msgs:
            t = stamp_ns(m)
            current_a, hip_rate, hip = m.vector.x, m.vector.y, m.vector.z
            out = plant.step(current_a if self.active else 0.0, hip_rate, hip)
            answer = plant.answer
            j = self.joint_out.msg
            if answer is None:  # no answer this sample: the hip as commanded, nothing driven
                j.position, j.velocity = [hip], [hip_rate]
            else:
                j.position, j.velocity = [answer.hip_rad], [answer.hip_rate_rad_s]
            j.effort = [float(out.joint_torque_nm)]
            self.joint_out.publish(t)
            e = self.electrical_out.msg.vector
            e.x, e.y, e.z = (float(out.current_a), float(out.voltage_v),
                             float(out.motor_speed_rad_s))
            self.electrical_out.publish(t)
            if len(plant.faults) > self.reported:
                self.report_faults(t)

    def on_quiet_faults(self):
        plant = self.plant
        if plant is not None and len(plant.faults) > self.reported:
            self.report_faults(self.get_clock().now().nanoseconds)

    # --- diagnostics -------------------------------------------------------------------------

    def report_faults(self, t_ns: int) -> None:
        faults = self.plant.faults
        for f in faults[self.reported:]:
            self.get_logger().error(f'drive fault: {f.kind}: {f}')
            self.report(DiagnosticStatus.ERROR, f'{f.kind}: {f}', t_ns, fault=f.kind)
        self.reported = len(faults)

    def report(self, level, message: str, t_ns: int | None = None, **values) -> None:
        if t_ns is None:
            t_ns = self.get_clock().now().nanoseconds
        p = self.params.config
        self.diag_pub.publish(DiagnosticArray(header=header(t_ns, ''), status=[DiagnosticStatus(
            level=level, name=C.DRIVE_STATUS_NAME, message=message,
            hardware_id=f'{p.interface}:{p.channel}/{p.node_id}',
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])]))


def main(args=None):
    spin(DriveNode, args=args)
