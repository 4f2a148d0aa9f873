"""Insole clouds to and from plain floats (a node's one sample) as to and from arrays."""

import pytest

rclpy = pytest.importorskip(
    'rclpy', reason='rclpy (ROS 2 Jazzy) is not installed here: ros_io needs the real rclpy')

import numpy as np  # noqa: E402
from sensor_msgs.msg import PointCloud2, PointField  # noqa: E402
from sensor_msgs_py import point_cloud2  # noqa: E402

from ergoskel_common import contract as C  # noqa: E402
from ergoskel_common.ros_io import cloud, cloud_columns, cloud_values, fill_cloud, \
    header  # noqa: E402

ROWS = [(0.035, 0.0, 0.0, 1.25), (0.115, 0.0, 0.0, -0.5), (0.175, 0.0, 0.0, float('nan')),
        (0.235, 0.0, 0.0, 4.0)]


def test_a_cloud_of_floats_is_the_cloud_of_the_array():
    from_array = cloud(7, C.INSOLE_FRAME, C.VOLTAGE_POINT_FIELDS, np.array(ROWS))
    from_floats = fill_cloud(PointCloud2(header=header(7, C.INSOLE_FRAME)),
                             C.VOLTAGE_POINT_FIELDS, ROWS)
    assert bytes(from_floats.data) == bytes(from_array.data)
    assert from_floats == from_array
    x, voltage = cloud_values(from_floats, ('x', 'voltage'))
    assert x == (0.035, 0.115, 0.175, 0.235) and all(type(v) is float for v in voltage)
    np.testing.assert_array_equal(voltage, [r[3] for r in ROWS])
    np.testing.assert_array_equal(np.array(cloud_values(from_floats, C.VOLTAGE_POINT_FIELDS)).T,
                                  cloud_columns(from_floats, C.VOLTAGE_POINT_FIELDS))


def test_another_layout_is_read_through_sensor_msgs_py():
    """FLOAT32 fields with the voltage first: not the packed layout, read the general way."""
    fields = [PointField(name=n, offset=4 * k, datatype=PointField.FLOAT32, count=1)
              for k, n in enumerate(('voltage', 'x', 'y', 'z'))]
    msg = point_cloud2.create_cloud(header(7, C.INSOLE_FRAME), fields,
                                    [(r[3], r[0], r[1], r[2]) for r in ROWS])
    x, voltage = cloud_values(msg, ('x', 'voltage'))
    np.testing.assert_array_equal(x, np.float32([r[0] for r in ROWS]))
    np.testing.assert_array_equal(voltage, np.float32([r[3] for r in ROWS]))


def _stream_messages(k: int):
    """One message of each stream type the graph publishes, as its nodes fill them."""
    from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
    from sensor_msgs.msg import JointState

    from ergoskel_common.ros_io import joint_state
    out = [cloud(k, C.INSOLE_FRAME, C.VOLTAGE_POINT_FIELDS, np.array(ROWS) * k),
           cloud(k, C.INSOLE_FRAME, C.FORCE_POINT_FIELDS, np.ones((4, 5)) * k),
           joint_state(k, C.HIP_FRAME, C.DEVICE_JOINTS, [0.1 * k, -0.2], [k, 2.0]),
           joint_state(k, C.HIP_FRAME, ('motor',), [k], [0.5], [-1.5 * k])]
    for msg_type in (PointStamped, Vector3Stamped, WrenchStamped):
        msg = msg_type(header=header(k * 1_000_000_007, C.HIP_FRAME))
        for field in msg.get_fields_and_field_types():
            if field != 'header':
                inner = getattr(msg, field)
                for sub in inner.get_fields_and_field_types():
                    value = getattr(inner, sub)
                    if isinstance(value, float):
                        setattr(inner, sub, 0.25 * k - 1.0)
        out.append(msg)
    assert {type(m) for m in out} >= {PointCloud2, JointState, WrenchStamped}
    return out


def test_wire_gives_rclpys_bytes_and_messages_on_every_stream_type():
    """What the nodes publish as bytes is what rclpy would serialize, and what they read
    from bytes is what rclpy would deserialize (stream.wire, StampedPublisher.wire)."""
    from rclpy.serialization import deserialize_message, serialize_message

    from ergoskel_common.ros_io import copy_message
    from ergoskel_common.wire import Wire

    for first, later in zip(_stream_messages(1), _stream_messages(3)):
        out, into = Wire(serialize_message, copy_message), Wire(serialize_message, copy_message)
        for msg in (first, later):
            assert out.encode(msg) == serialize_message(msg), type(msg).__name__
        into.learn(deserialize_message(serialize_message(first), type(first)),
                   serialize_message(first))
        got = into.decode(serialize_message(later))
        assert got is not None and got == deserialize_message(serialize_message(later),
                                                              type(later))


def test_a_float32_cloud_is_read_by_wire_too():
    from rclpy.serialization import serialize_message

    from ergoskel_common.ros_io import copy_message
    from ergoskel_common.wire import Wire

    fields = [PointField(name=n, offset=4 * k, datatype=PointField.FLOAT32, count=1)
              for k, n in enumerate(('voltage', 'x', 'y', 'z'))]
    msgs = [point_cloud2.create_cloud(header(k, C.INSOLE_FRAME), fields,
                                      [(r[3] * k, r[0], r[1], r[2]) for r in ROWS])
            for k in (1, 2)]
    wire = Wire(serialize_message, copy_message)
    wire.learn(msgs[0], serialize_message(msgs[0]))
    assert wire.decode(serialize_message(msgs[1])) == msgs[1]
