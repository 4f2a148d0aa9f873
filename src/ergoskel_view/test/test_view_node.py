"""The view node under real rclpy: what it draws, when, and for which wearer (the
required_torque node's, asked for at start and followed when it changes)."""

import math

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: node tests need the real rclpy')

from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from ergoskel_common import contract as C  # noqa: E402
from ergoskel_common.params import build  # noqa: E402
from ergoskel_common.ros_io import joint_state, point, vector, wrench  # noqa: E402
from ergoskel_common.ros_testing import Probe  # noqa: E402
from ergoskel_estimation.required_torque import TorqueParams  # noqa: E402
from ergoskel_estimation.required_torque_node import RequiredTorqueNode  # noqa: E402
from ergoskel_view.markers import MARKERS, ViewParams, marker_values  # noqa: E402
from ergoskel_view.skeleton import MOVING, Skeleton, moving_transforms  # noqa: E402
from ergoskel_view.urdf import robot_description  # noqa: E402
from ergoskel_view.view_node import ViewNode  # noqa: E402

WEARER = {'body_mass_kg': 61.0, 'height_m': 1.62}


@pytest.fixture
def ros():
    rclpy.init(args=['--ros-args'] + [a for k, v in WEARER.items() for a in ('-p', f'{k}:={v}')])
    yield
    rclpy.shutdown()


def _sample(probe, t, torso, hip, hd, load_kg, tau):
    probe.publish(C.JOINT_STATES, joint_state(t, C.HIP_FRAME, C.DEVICE_JOINTS, [hip, torso],
                                              [0.0, 0.0]))
    probe.publish(C.HD, point(t, C.L5S1_FRAME, y=hd))
    probe.publish(C.INSOLE_COP, point(t, C.INSOLE_FRAME, x=0.12))
    probe.publish(C.LOAD, vector(t, C.L5S1_FRAME, x=load_kg))
    probe.publish(C.REQUIRED_TORQUE, wrench(t, C.HIP_FRAME, torque_x=tau))
    probe.publish(C.SPRING_TORQUE, wrench(t, C.HIP_FRAME, torque_x=0.4 * tau))
    probe.publish(C.TORQUE_COMMAND, wrench(t, C.HIP_FRAME, torque_x=0.5 * tau))


def test_view_node_draws_the_first_sample_of_each_period(ros):
    wearer_node = RequiredTorqueNode()  # given WEARER on the command line
    probe = Probe(ViewNode(), {C.TF: TFMessage, C.VIEW_MARKERS: MarkerArray},
                  {C.JOINT_STATES: JointState, C.HD: PointStamped, C.INSOLE_COP: PointStamped,
                   C.LOAD: Vector3Stamped, C.REQUIRED_TORQUE: WrenchStamped,
                   C.SPRING_TORQUE: WrenchStamped, C.TORQUE_COMMAND: WrenchStamped})
    latched = []
    probe.probe.create_subscription(
        String, C.ROBOT_DESCRIPTION, latched.append,
        QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    probe.executor.add_node(wearer_node)
    try:
        probe.spin_until(lambda: latched)  # the view has asked required_torque for the wearer
        # The probe waited for one subscriber per input, and required_torque takes the angles
        # and HD too: wait for the view's own, or a sample can go to required_torque alone.
        takers = {t: sum(t in C.NODES[n].subscribes for n in ('view', 'required_torque'))
                  for t in probe.pubs}
        probe.spin_until(lambda: all(p.get_subscription_count() >= takers[t]
                                     for t, p in probe.pubs.items()))
        sk = Skeleton.of(build(TorqueParams, WEARER))
        assert latched[0].data == robot_description(sk)
        period = int(ViewParams().publish_period_s * 1e9)
        samples = [(2 * period, 0.9, 1.2, 0.35, 10.0, 40.0),
                   (2 * period + 1_000_000, 0.95, 1.25, 0.36, 10.0, 42.0),  # same period
                   (3 * period, 1.0, 1.3, 0.37, 10.0, 44.0)]
        for s in samples:
            _sample(probe, *s)
        # A hold input past the last sample releases it.
        probe.publish(C.JOINT_STATES, joint_state(4 * period, C.HIP_FRAME, C.DEVICE_JOINTS,
                                                  [0.0, 0.0], [0.0, 0.0]))
        tfs = probe.wait_for(C.TF, 2)
        markers = probe.wait_for(C.VIEW_MARKERS, 2)
        assert len(tfs) == 2 and len(markers) == 2
        for msg, (t, torso, hip, hd, load, tau) in zip(tfs, (samples[0], samples[2])):
            want = moving_transforms(torso, hip, hd, sk)
            assert [(tf.header.frame_id, tf.child_frame_id) for tf in msg.transforms] \
                == list(MOVING)
            for tf in msg.transforms:
                assert tf.header.stamp.sec * 10**9 + tf.header.stamp.nanosec == t
                (x, y, z), (qx, qy, qz, qw) = want[tf.child_frame_id]
                got = tf.transform
                assert (got.translation.x, got.translation.y, got.translation.z) == (x, y, z)
                assert (got.rotation.x, got.rotation.y, got.rotation.z, got.rotation.w) \
                    == (qx, qy, qz, qw)
        drawn = marker_values(sk, ViewParams(), torso_rad=1.0, hip_rad=1.3, hd_m=0.37,
                              cop_m=0.12, load_kg=10.0, required_nm=44.0, spring_nm=17.6,
                              motor_nm=22.0, level=0)
        last = {spec.name: m for spec, m in zip(MARKERS, markers[1].markers)}
        assert math.isclose(last['load'].scale.x, drawn['load']['scale'][0])
        assert last['required_torque'].points[1].x == drawn['required_torque']['points'][1][0]
        assert last['hd'].points[2].z == drawn['hd']['points'][2][2]
        assert [m.header.frame_id for m in markers[1].markers] == [s.frame for s in MARKERS]

        # A new stature on required_torque: the view follows, a new URDF goes out.
        wearer_node.set_parameters([Parameter('height_m', value=1.81)])
        probe.spin_until(lambda: len(latched) > 1)
        taller = Skeleton.of(build(TorqueParams, {**WEARER, 'height_m': 1.81}))
        assert latched[-1].data == robot_description(taller)
    finally:
        probe.executor.remove_node(wearer_node)
        wearer_node.destroy_node()
        probe.close()
