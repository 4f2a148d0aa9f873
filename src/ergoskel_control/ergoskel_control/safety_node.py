"""safety: the supervisor between the PID and the motor; the last word on the current.

    /control/current_command (Vector3Stamped) ─┐
    /insole/right/voltage, /forces, /load, /cop ├─> /safety/motor_command (Vector3Stamped:
    /exo/joint_states (JointState, held)        │     x current A, y hip velocity rad/s,
    /motor/electrical (answer to k-1)          ─┘     z hip flexion rad)
    /safety/estop (std_msgs/Bool, true = stop)  ──> /diagnostics (DiagnosticArray: every trip
    /safety/rearm (std_srvs/Trigger service)          and re-arm, and the state once a second)
    /diagnostics (ergoskel/drive: a CiA 402 drive's faults) ─┘

Sample k is judged once the drive has answered k-1, as in the replay (or,
past ``loop_max_wait_samples`` queued samples, on its newest answer). A
watchdog timer keeps the supervisor stepping when samples stop coming: after
``stale_timeout_s`` of silence on the node's clock it trips and publishes the
ramp to zero, one command per sample period, stamped on from the last sample
half a period off the sample grid. On a bag's clock (``use_sim_time``), a sample
that comes before the first /clock tick is taken as arriving at that tick.

A managed node (``ergoskel_common.ros_lifecycle``): until it is active it judges
every sample as usual but takes zero for the PID's current, so the command ramps
to zero at the supervisor's rate limit and stays there; a fault latched before
still needs its re-arm after activation (a lifecycle transition never clears one).
"""

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from ergoskel_common import contract as C
from ergoskel_common.ros_io import StampedPublisher, cloud_values, header, joint_values, \
    stamp_ns, subscribe
from ergoskel_common.ros_lifecycle import ManagedNode
from ergoskel_common.ros_params import StageParameters
from ergoskel_common.ros_spin import spin
from ergoskel_common.sync import Joiner, LoopGate

from .safety import ARMED, ESTOPPED, Fault, FrozenRun, SafetyParams, Supervisor, \
    fault_names, frozen_flag, reading_faults

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # e-stop, diagnostics
STATE = {ARMED: 'armed', 1: 'stopped', ESTOPPED: 'emergency stop'}


class SafetyNode(ManagedNode):

    NODE_NAME = 'safety'  # contract.NODES

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = StageParameters(self, SafetyParams)
        self.sup = Supervisor(self.params.config)
        self.frozen = FrozenRun()
        # A sample's readings are checked once they are all in (the loop's lock step does
        # not hold them up); the PID's current then joins them.
        self.readings = Joiner(exact=('voltage', 'forces', 'load', 'cop'), hold=('joints',))
        self.joiner = Joiner(exact=('current', 'checked'))
        self.gate = LoopGate(self.params.config.loop_max_wait_samples)
        self.last = None          # (stamp, command, torso, hip, hip rate) of the last sample
        self.last_arrival = None  # node clock at the last sample
        self.published = 0        # stamp of the last command published
        self.reported = 0         # events already on /diagnostics
        self.command_out = StampedPublisher(self, Vector3Stamped, C.SAFETY_COMMAND, C.HIP_FRAME)
        self.diag_pub = self.create_publisher(DiagnosticArray, C.DIAGNOSTICS, COMMAND_QOS)
        # Served in this order at a wake-up that finds several ready: the e-stop first.
        subscribe(self, Bool, C.ESTOP, self.on_estop, COMMAND_QOS)
        subscribe(self, Vector3Stamped, C.MOTOR_ELECTRICAL, self.on_electrical)
        subscribe(self, Vector3Stamped, C.CURRENT_COMMAND, self.on_current)
        subscribe(self, PointCloud2, C.INSOLE_VOLTAGE, lambda ms: self.on_inputs(
            'voltage', ms, lambda m: cloud_values(m, ('voltage',))[0]))
        subscribe(self, PointCloud2, C.INSOLE_FORCES, lambda ms: self.on_inputs(
            'forces', ms, lambda m: cloud_values(m, ('force', 'saturated'))))
        subscribe(self, WrenchStamped, C.INSOLE_LOAD,
                  lambda ms: self.on_inputs('load', ms, lambda m: m.wrench.force.z))
        subscribe(self, PointStamped, C.INSOLE_COP,
                  lambda ms: self.on_inputs('cop', ms, lambda m: m.point.x))
        subscribe(self, JointState, C.JOINT_STATES, self.on_joints)
        # A CiA 402 drive in the motor's place says on /diagnostics when it has failed.
        self.drive_fault = 0  # Fault.DRIVE while the drive's last word was a fault
        subscribe(self, DiagnosticArray, C.DIAGNOSTICS, self.on_diagnostics, COMMAND_QOS)
        self.create_service(Trigger, C.REARM_SERVICE, self.on_rearm)
        p = self.params.config
        self.create_timer(max(p.stale_timeout_s / 2.0, p.sample_period_s), self.watchdog)
        self.create_timer(1.0, self.heartbeat)

    # --- inputs -----------------------------------------------------------------------------

    def on_inputs(self, key, msgs, value):
        self.check([s for m in msgs for s in self.readings.add(key, stamp_ns(m), value(m))])

    def on_joints(self, msgs):
        released = []
        for m in msgs:
            (hip, torso), (hip_rate, _) = joint_values(m, C.DEVICE_JOINTS)
            t = stamp_ns(m)
            released += self.readings.add('joints', t, (t, hip, torso, hip_rate))
        self.check(released)

    def on_current(self, msgs):
        self.judge([s for m in msgs for s in self.joiner.add('current', stamp_ns(m), m.vector.x)])

    def on_electrical(self, msgs):
        released = []
        for m in msgs:
            v = m.vector
            released += self.gate.measurement(stamp_ns(m), (v.x, v.y, v.z))
        self.act(released)

    def on_diagnostics(self, msgs):
        for status in (s for m in msgs for s in m.status if s.name == C.DRIVE_STATUS_NAME):
            failed = status.level == DiagnosticStatus.ERROR
            if failed and not self.drive_fault:
                self.get_logger().error(f'drive fault: {status.message}')
            self.drive_fault = int(Fault.DRIVE) if failed else 0

    def check(self, samples):
        """Fault bits of complete readings, one sample at a time in plain floats, then on to
        the join with the PID's current."""
        p = self.params.config
        checked = []
        for t, s in samples:
            joints_t, hip, torso, hip_rate = s['joints']
            force, saturated = s['forces']
            volts = s['voltage']
            faults = reading_faults(
                p, voltage_v=volts, force_n=force, saturated=[v > 0.5 for v in saturated],
                total_force_n=s['load'], cop_m=s['cop'], torso_rad=torso, hip_rad=hip,
                hip_rate_rad_s=hip_rate, insole_age_s=0.0, joints_age_s=(t - joints_t) * 1e-9,
                frozen=frozen_flag(volts, p, self.frozen))
            checked += self.joiner.add('checked', t, ((hip, torso, hip_rate), faults))
        self.judge(checked)

    def judge(self, samples):
        self.act([r for t, s in samples for r in self.gate.setpoint(t, s)])

    # --- the supervisor ---------------------------------------------------------------------

    def act(self, samples):
        if samples:
            self.last_arrival = self.get_clock().now()
        for t, s, measured in samples:
            (hip, torso, hip_rate), faults = s['checked']
            self.last = (t, s['current'], torso, hip, hip_rate)
            self.step(t, s['current'], faults, torso, hip, hip_rate,
                      measured if measured is not None else (0.0, 0.0, 0.0))

    def step(self, t, command, faults, torso, hip, hip_rate, measured):
        current = self.sup.step(t, command if self.active else 0.0, faults | self.drive_fault,
                                torso, *measured)
        v = self.command_out.msg.vector
        v.x, v.y, v.z = float(current), float(hip_rate), float(hip)
        self.command_out.publish(t)
        self.published = t
        self.report(t)

    def watchdog(self):
        """No sample for stale_timeout_s: keep stepping, with the inputs marked stale."""
        if self.last is None:
            return
        p = self.params.config
        now = self.get_clock().now()
        if self.last_arrival.nanoseconds == 0:
            # The sample came before this node heard its clock (use_sim_time, a played
            # bag's first /clock still on its way): its silence counts from now, not from
            # the epoch, which would be a bag's whole date of silence.
            self.last_arrival = now
            return
        silent_s = (now - self.last_arrival).nanoseconds * 1e-9
        if silent_s <= p.stale_timeout_s:
            return
        t0, command, torso, hip, hip_rate = self.last
        period_ns = int(round(p.sample_period_s * 1e9))
        due = t0 + int(silent_s * 1e9)
        limit = t0 + int(math.ceil((p.zero_within_s + 0.01) / p.sample_period_s)) * period_ns
        # Ticks half a period off the sample grid: a late sample never shares a stamp with
        # one, so the drive never gets two commands stamped alike.
        t = max(self.published, t0 + period_ns // 2 - period_ns)
        if (t - t0) % period_ns == 0:
            t += period_ns // 2 - period_ns
        while t + period_ns <= min(due, limit):  # stop once the ramp has surely reached zero
            t += period_ns
            self.step(t, command, int(Fault.STALE_INPUT), torso, hip, hip_rate,
                      (self.sup.current_a, 0.0, 0.0))

    def on_estop(self, msgs):
        if any(m.data for m in msgs):
            t = self.last[0] if self.last else 0
            self.sup.estop(t, 'emergency stop on ' + C.ESTOP)
            self.get_logger().error('EMERGENCY STOP: ramping the motor current to zero')
            self.report(t)

    def on_rearm(self, request, response):
        t = self.last[0] if self.last else 0
        response.success, response.message = self.sup.rearm(t, 'deliberate re-arm (service)')
        if response.success:  # rclpy wants one severity per logging call site
            self.get_logger().info(f're-arm accepted: {response.message}')
        else:
            self.get_logger().warning(f're-arm refused: {response.message}')
        self.report(t)
        return response

    # --- diagnostics ------------------------------------------------------------------------

    def report(self, t):
        for e in self.sup.events[self.reported:]:
            self.diag_pub.publish(self.status(t, bytes([e.level]), e.message, **e.values()))
            if e.kind == 'trip':
                self.get_logger().error(f'trip: {e.message}')
        self.reported = len(self.sup.events)

    def heartbeat(self):
        state = self.sup.state
        level = DiagnosticStatus.OK if state == ARMED else DiagnosticStatus.ERROR
        self.diag_pub.publish(self.status(self.last[0] if self.last else 0, level,
                                          STATE[state], state=STATE[state],
                                          latched=','.join(fault_names(self.sup.latched)),
                                          active=self.active))

    def status(self, t, level, message, **values):
        return DiagnosticArray(header=header(t, ''), status=[DiagnosticStatus(
            level=level, name=C.SAFETY_STATUS_NAME, message=message, hardware_id=C.HIP_FRAME,
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])])


def main(args=None):
    spin(SafetyNode, args=args)
