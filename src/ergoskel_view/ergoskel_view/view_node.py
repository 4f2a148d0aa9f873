"""view: the wearer's URDF, its frames and markers, for RViz and Foxglove.

    /exo/joint_states (JointState, held) ───┐   /robot_description (String, latched)
    /estimation/hd, /insole/right/cop,      ├─> /tf_static (TFMessage, latched)
    /estimation/load, /estimation/          │   /tf (TFMessage: the moving frames)
      required_torque, /control/            │   /view/markers (MarkerArray)
      spring_torque, /control/torque_command┘
    /diagnostics (the supervisor's level)

One drawing per ``publish_period_s`` of sample time (the first sample of each),
from the same numbers as the replay's bag (ergoskel_runtime.view). Each input
keeps only the samples drawn, before any join: the node sees every sample of
seven 1 kHz streams and draws one in twenty. The wearer
(mass, stature, segment fractions) is the one the estimate models: this node asks
the required_torque node for its parameters, draws nothing until it has them, and
asks again at each change /parameter_events announces.
"""

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import GetParameters
from geometry_msgs.msg import Point, PointStamped, TransformStamped, Vector3Stamped, \
    WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_parameter_events
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_ros import StaticTransformBroadcaster, TransformBroadcaster
from visualization_msgs.msg import Marker, MarkerArray

from ergoskel_common import contract as C
from ergoskel_common.params import ParamError, build, infos
from ergoskel_common.ros_io import header, joint_values, stamp_ns, subscribe
from ergoskel_common.ros_params import StageParameters, plain
from ergoskel_common.ros_spin import spin
from ergoskel_common.sync import Joiner
from ergoskel_estimation.required_torque import TorqueParams

from .markers import MARKERS, NAMESPACE, ViewParams, marker_values
from .skeleton import MOVING, Skeleton, moving_transforms
from .urdf import robot_description

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)  # as robot_state_publisher
DRAWING_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
EXACT = ('hd', 'cop', 'load', 'required', 'spring', 'motor')
WEARER_NODE = '/required_torque'  # whose parameters are the wearer
WEARER_SERVICE = WEARER_NODE + '/get_parameters'  # the one call the view needs (SROS2)
ASK_EVERY_S = 0.5                # of wall time, until the wearer node answers


class ViewNode(Node):

    NODE_NAME = 'view'  # contract.NODES

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = StageParameters(self, ViewParams, on_change=self.on_params)
        self.on_params(self.params.config)
        self.wearer, self.skeleton, self.asked = None, None, None
        self.wearer_names = [i.name for i in infos(TorqueParams)]
        self.wearer_client = self.create_client(GetParameters, WEARER_SERVICE)
        self.joiner = Joiner(exact=EXACT, hold=('angles',))
        self.level = 0           # the supervisor's last diagnostic level
        self.last_period = None  # the sample-time period last drawn
        self.description_pub = self.create_publisher(String, C.ROBOT_DESCRIPTION, LATCHED)
        self.static_tf = StaticTransformBroadcaster(self)
        self.tf = TransformBroadcaster(self)
        self.markers_pub = self.create_publisher(MarkerArray, C.VIEW_MARKERS, DRAWING_QOS)
        self.transforms, self.drawing = _transforms(), _drawing()
        # A steady timer: on a bag's clock, time stands still until the bag plays.
        self.ask_timer = self.create_timer(ASK_EVERY_S, self.ask_wearer,
                                           clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_subscription(ParameterEvent, C.PARAMETER_EVENTS, self.on_parameter_event,
                                 qos_profile_parameter_events)
        self.last_seen = {}  # input -> stamp of its last message
        def take(key, value_of):
            def on_messages(msgs):
                for m in msgs:
                    t = stamp_ns(m)
                    if self.drawn(key, t):
                        self.draw(self.joiner.add(key, t, value_of(m)))
            return on_messages
        subscribe(self, PointStamped, C.HD, take('hd', lambda m: m.point.y))
        subscribe(self, PointStamped, C.INSOLE_COP, take('cop', lambda m: m.point.x))
        subscribe(self, Vector3Stamped, C.LOAD, take('load', lambda m: m.vector.x))
        subscribe(self, WrenchStamped, C.REQUIRED_TORQUE,
                  take('required', lambda m: m.wrench.torque.x))
        subscribe(self, WrenchStamped, C.SPRING_TORQUE,
                  take('spring', lambda m: m.wrench.torque.x))
        subscribe(self, WrenchStamped, C.TORQUE_COMMAND,
                  take('motor', lambda m: m.wrench.torque.x))
        subscribe(self, JointState, C.JOINT_STATES,
                  take('angles', lambda m: joint_values(m, C.DEVICE_JOINTS)[0]))
        self.create_subscription(DiagnosticArray, C.DIAGNOSTICS, self.on_diagnostics,
                                 DRAWING_QOS)

    def ask_wearer(self) -> None:
        if self.asked is None and self.wearer_client.service_is_ready():
            self.asked = self.wearer_client.call_async(
                GetParameters.Request(names=self.wearer_names))
            self.asked.add_done_callback(self.on_wearer_values)

    def on_wearer_values(self, future) -> None:
        if future.exception() is not None:  # the call failed: ask again at the next tick
            self.asked = None
            return
        values = future.result().values
        self.set_wearer({n: plain(parameter_value_to_python(v))
                         for n, v in zip(self.wearer_names, values)})
        self.ask_timer.cancel()

    def on_parameter_event(self, event: ParameterEvent) -> None:
        """A change of the wearer: ask required_torque again rather than take the event's
        values, since any node may publish /parameter_events but only the graph's own
        enclaves may answer for required_torque (docs/security.md)."""
        if event.node != WEARER_NODE or self.wearer is None:
            return
        if any(p.name in self.wearer_names for p in event.changed_parameters):
            self.asked = None
            self.ask_timer.reset()
            self.ask_wearer()

    def set_wearer(self, values: dict) -> None:
        """A new wearer: a new URDF and new fixed frames, published latched."""
        try:
            self.wearer = build(TorqueParams, values, self.wearer)
        except ParamError as exc:  # required_torque accepted it; a newer ergoskel may differ
            self.get_logger().error(f'{WEARER_NODE} gives a wearer this view refuses: {exc}')
            return
        self.skeleton = Skeleton.of(self.wearer)
        self.description_pub.publish(String(data=robot_description(self.skeleton)))
        stamp = self.get_clock().now().to_msg()
        fixed = []
        for parent, child, xyz, q in self.skeleton.static_transforms():
            t = TransformStamped(child_frame_id=child)
            t.header.stamp, t.header.frame_id = stamp, parent
            tr = t.transform
            tr.translation.x, tr.translation.y, tr.translation.z = xyz
            tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w = q
            fixed.append(t)
        self.static_tf.sendTransform(fixed)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == C.SAFETY_STATUS_NAME:
                self.level = int.from_bytes(status.level, 'little') \
                    if isinstance(status.level, bytes) else int(status.level)

    def on_params(self, params: ViewParams) -> None:
        self.period_ns = int(round(params.publish_period_s * 1e9))  # read on every message

    def drawn(self, key: str, t: int) -> bool:
        """Whether sample ``t`` of input ``key`` is one the view draws: the first of its
        period on that input (every input carries every sample, so all agree)."""
        last, self.last_seen[key] = self.last_seen.get(key), t
        return last is None or t // self.period_ns > last // self.period_ns

    def draw(self, samples) -> None:
        period_ns = self.period_ns
        for t, s in samples:
            if self.skeleton is None:  # the wearer not known yet: nothing to draw with
                continue
            if self.last_period is not None and t // period_ns <= self.last_period:
                continue
            self.last_period = t // period_ns
            hip, torso = s['angles']
            moving = moving_transforms(torso, hip, s['hd'], self.skeleton)
            stamp = header(t, '').stamp
            for tf, (_, child) in zip(self.transforms, MOVING):
                (x, y, z), (qx, qy, qz, qw) = moving[child]
                tf.header.stamp = stamp
                v, r = tf.transform.translation, tf.transform.rotation
                v.x, v.y, v.z = float(x), float(y), float(z)
                r.x, r.y, r.z, r.w = float(qx), float(qy), float(qz), float(qw)
            self.tf.sendTransform(self.transforms)
            self.markers_pub.publish(self.markers(stamp, torso, hip, s))

    def markers(self, stamp, torso: float, hip: float, s: dict) -> MarkerArray:
        values = marker_values(self.skeleton, self.params.config, torso_rad=torso, hip_rad=hip,
                               hd_m=s['hd'], cop_m=s['cop'], load_kg=s['load'],
                               required_nm=s['required'], spring_nm=s['spring'],
                               motor_nm=s['motor'], level=self.level)
        for m, spec in zip(self.drawing.markers, MARKERS):
            v = values[spec.name]
            m.header.stamp = stamp
            m.pose.position.x, m.pose.position.y, m.pose.position.z = map(float, v['position'])
            m.scale.x, m.scale.y, m.scale.z = map(float, v['scale'])
            m.color.r, m.color.g, m.color.b, m.color.a = map(float, v['rgba'])
            for point, (x, y, z) in zip(m.points, v['points']):
                point.x, point.y, point.z = float(x), float(y), float(z)
        return self.drawing


def _transforms() -> list:
    """The moving frames' TransformStamped, made once and refilled: rosidl's constructors
    cost more than the drawing's arithmetic."""
    return [TransformStamped(header=header(0, parent), child_frame_id=child)
            for parent, child in MOVING]


def _drawing() -> MarkerArray:
    """The markers of :data:`MARKERS`, made once and refilled (their numbers change only)."""
    out = MarkerArray()
    for k, spec in enumerate(MARKERS):
        m = Marker(header=header(0, spec.frame), ns=NAMESPACE, id=k, type=spec.kind,
                   action=Marker.ADD)
        m.pose.orientation.w = 1.0
        m.points = [Point() for _ in range(spec.points)]
        out.markers.append(m)
    return out


def main(args=None):
    spin(ViewNode, args=args)
