"""The insole and COP nodes under real rclpy: same numbers as the stage functions."""

import numpy as np
import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: node tests need the real rclpy')

from geometry_msgs.msg import PointStamped, WrenchStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402

from ergoskel_common import contract as C  # noqa: E402
from ergoskel_common.ros_io import cloud, cloud_columns, stamp_ns  # noqa: E402
from ergoskel_common.ros_testing import Probe  # noqa: E402
from ergoskel_sensing.cop import CopParams, cop_x  # noqa: E402
from ergoskel_sensing.cop_node import CopNode  # noqa: E402
from ergoskel_sensing.insole import InsoleParams, sensor_forces, total_force  # noqa: E402
from ergoskel_sensing.insole_node import InsoleNode  # noqa: E402

X = np.array(CopParams().sensor_x_m)


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def test_insole_node(ros):
    probe = Probe(InsoleNode(), {C.INSOLE_FORCES: PointCloud2, C.INSOLE_LOAD: WrenchStamped},
                  {C.INSOLE_VOLTAGE: PointCloud2})
    try:
        volts = np.array([[1.2, 0.1, 2.5, 4.2], [0.0, 0.3, 1.0, 0.7]])
        for k, v in enumerate(volts):
            rows = np.column_stack([X, np.zeros(4), np.zeros(4), v])
            probe.publish(C.INSOLE_VOLTAGE, cloud(1000 + k, C.INSOLE_FRAME,
                                                  C.VOLTAGE_POINT_FIELDS, rows))
        forces = probe.wait_for(C.INSOLE_FORCES, 2)
        loads = probe.wait_for(C.INSOLE_LOAD, 2)
        want_f, want_sat = sensor_forces(volts, InsoleParams())
        for k in range(2):
            got = cloud_columns(forces[k], C.FORCE_POINT_FIELDS)
            np.testing.assert_array_equal(got[:, 3], want_f[k])
            np.testing.assert_array_equal(got[:, 4], want_sat[k])
            assert stamp_ns(forces[k]) == stamp_ns(loads[k]) == 1000 + k
            assert loads[k].wrench.force.z == total_force(want_f[k], InsoleParams())
        assert want_sat[0, 3]  # 4.2 V is past full scale
    finally:
        probe.close()


def test_cop_node_and_live_weights(ros):
    node = CopNode()
    probe = Probe(node, {C.INSOLE_COP: PointStamped}, {C.INSOLE_FORCES: PointCloud2})
    try:
        f = np.array([100.0, 20.0, 150.0, 40.0])
        rows = np.column_stack([X, np.zeros(4), np.zeros(4), f, np.zeros(4)])
        msg = cloud(7, C.INSOLE_FRAME, C.FORCE_POINT_FIELDS, rows)
        probe.publish(C.INSOLE_FORCES, msg)
        assert probe.wait_for(C.INSOLE_COP, 1)[0].point.x == cop_x(f, CopParams())
        res = node.set_parameters([Parameter('weights', value=[1.0, 1.0, 1.0, 1.0])])
        assert res[0].successful
        probe.publish(C.INSOLE_FORCES, msg)
        assert probe.wait_for(C.INSOLE_COP, 2)[1].point.x == pytest.approx(
            float(np.dot(f, X) / f.sum()))
        bad = node.set_parameters([Parameter('weights', value=[0.0, 0.0, 0.0, 0.0])])
        assert not bad[0].successful and 'weights must not all be zero' in bad[0].reason
        assert list(node.get_parameter('weights').value) == [1.0, 1.0, 1.0, 1.0]
    finally:
        probe.close()
