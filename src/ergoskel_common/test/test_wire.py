"""wire: a stream's message to and from CDR in one struct call, checked against rosbags'
serializer byte for byte (rclpy's is checked in test_ros_io.py where rclpy is installed)."""

import copy
import math

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from ergoskel_common.wire import Wire

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types


def serialize(msg):
    return bytes(TS.serialize_cdr(msg, msg.__msgtype__))


def header(sec=12, nanosec=345_000_000, frame='hip'):
    return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=sec, nanosec=nanosec), frame_id=frame)


def vector3(x, y, z, frame='hip', sec=12):
    return T['geometry_msgs/msg/Vector3Stamped'](
        header=header(sec, frame=frame), vector=T['geometry_msgs/msg/Vector3'](x=x, y=y, z=z))


def wrench(fz, tx, sec=12):
    v3 = T['geometry_msgs/msg/Vector3']
    return T['geometry_msgs/msg/WrenchStamped'](header=header(sec), wrench=T[
        'geometry_msgs/msg/Wrench'](force=v3(x=0.0, y=0.0, z=fz), torque=v3(x=tx, y=0.0, z=0.0)))


def joints(position, velocity, names=('hip_flexion', 'torso_flexion'), sec=12):
    return T['sensor_msgs/msg/JointState'](
        header=header(sec), name=list(names), position=np.asarray(position, np.float64),
        velocity=np.asarray(velocity, np.float64), effort=np.zeros(0))


def cloud(rows, names=('x', 'y', 'z', 'voltage'), sec=12):
    pf = T['sensor_msgs/msg/PointField']
    fields = [pf(name=n, offset=8 * k, datatype=8, count=1) for k, n in enumerate(names)]
    rows = np.asarray(rows, '<f8')
    return T['sensor_msgs/msg/PointCloud2'](
        header=header(sec, frame='insole'), height=1, width=rows.shape[0], fields=fields,
        is_bigendian=False, point_step=8 * len(names), row_step=8 * len(names) * rows.shape[0],
        data=np.frombuffer(rows.tobytes(), np.uint8).copy(), is_dense=False)


STREAMS = {
    'Vector3Stamped': lambda k: vector3(0.1 * k, -2.5, 1e-9 * k, sec=k),
    'WrenchStamped': lambda k: wrench(700.5 + k, -31.25 * k, sec=k),
    'JointState': lambda k: joints([0.5 + k, -0.25], [0.01 * k, 3.0], sec=k),
    'PointCloud2': lambda k: cloud(np.arange(16.0).reshape(4, 4) * (k + 1), sec=k),
}


@pytest.mark.parametrize('kind', STREAMS)
def test_encode_gives_the_serializers_bytes(kind):
    wire = Wire(serialize)
    for k in range(3):  # the first makes the layout; the others use it
        msg = STREAMS[kind](k)
        assert wire.encode(msg) == serialize(msg)
    assert len(wire.layouts) == 1


@pytest.mark.parametrize('kind', STREAMS)
def test_decode_gives_each_message_back_and_leaves_the_prototype(kind):
    wire = Wire(serialize)
    first = STREAMS[kind](1)
    assert wire.decode(serialize(first)) is None  # a shape not seen: the deserializer's turn
    wire.learn(first, serialize(first))
    before = serialize(first)
    for k in (2, 7):
        raw = serialize(STREAMS[kind](k))
        got = wire.decode(raw)
        assert got is not None and serialize(got) == raw
        assert got.header.stamp.sec == k
    assert serialize(wire.layouts[next(iter(wire.layouts))].prototype) == before


def test_decoded_numbers_are_exact_and_nan_survives():
    wire = Wire(serialize)
    wire.learn(joints([0.0, 0.0], [0.0, 0.0]), serialize(joints([0.0, 0.0], [0.0, 0.0])))
    got = wire.decode(serialize(joints([math.pi, float('nan')], [-1e300, 5e-324])))
    assert got.position[0] == math.pi and math.isnan(got.position[1])
    assert list(got.velocity) == [-1e300, 5e-324]
    assert list(got.name) == ['hip_flexion', 'torso_flexion'] and len(got.effort) == 0


def test_another_shape_is_not_decoded_as_the_first():
    wire = Wire(serialize)
    wire.learn(vector3(1.0, 2.0, 3.0), serialize(vector3(1.0, 2.0, 3.0)))
    other_frame = serialize(vector3(1.0, 2.0, 3.0, frame='hop'))  # same length, other bytes
    assert wire.decode(other_frame) is None
    renamed = serialize(joints([1.0, 2.0], [3.0, 4.0], names=('hip_flexion', 'torso_flexiom')))
    jwire = Wire(serialize)
    jwire.learn(joints([1.0, 2.0], [3.0, 4.0]), serialize(joints([1.0, 2.0], [3.0, 4.0])))
    assert jwire.decode(renamed) is None
    assert jwire.decode(serialize(joints([1.0, 2.0, 3.0], [3.0, 4.0, 5.0],
                                         names=('a', 'b', 'c')))) is None


def test_a_middlewares_zero_padding_is_read_and_other_trailing_bytes_are_not():
    wire = Wire(serialize)
    msg = wrench(1.0, 2.0)
    raw = serialize(msg)
    wire.learn(msg, raw)
    for pad in range(8):
        assert wire.decode(raw + bytes(pad)) is not None
    assert wire.decode(raw + b'\x00\x00\x01') is None
    assert wire.decode(raw + bytes(8)) is None
    assert wire.decode(raw[:-1]) is None


def test_a_new_shape_gets_its_own_layout_up_to_the_limit():
    wire = Wire(serialize)
    for n in range(1, Wire.SHAPES + 1):
        msg = cloud(np.ones((n, 4)))
        assert wire.encode(msg) == serialize(msg)
    assert len(wire.layouts) == Wire.SHAPES
    assert wire.encode(cloud(np.ones((Wire.SHAPES + 1, 4)))) is None  # the serializer's turn


def test_a_value_struct_cannot_pack_is_left_to_the_serializer():
    wire = Wire(serialize)
    assert wire.encode(vector3(1.0, 2.0, 3.0)) is not None
    assert wire.encode(vector3(1.0, 2.0, 3.0, sec=2 ** 31)) is None  # out of int32
    bad = vector3(1.0, 2.0, 3.0)
    bad.vector.x = None
    assert wire.encode(bad) is None


def test_a_type_with_numbers_in_a_sequence_of_messages_is_left_to_the_serializer():
    tf = T['geometry_msgs/msg/TransformStamped'](
        header=header(), child_frame_id='trunk', transform=T['geometry_msgs/msg/Transform'](
            translation=T['geometry_msgs/msg/Vector3'](x=1.0, y=0.0, z=0.0),
            rotation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0)))
    msg = T['tf2_msgs/msg/TFMessage'](transforms=[tf])
    wire = Wire(serialize)
    assert wire.encode(msg) is None and wire.decode(serialize(msg)) is None
    assert 'transforms' in wire.unsupported


def test_the_message_encoded_is_not_changed():
    msg = STREAMS['PointCloud2'](3)
    kept = copy.deepcopy(msg)
    Wire(serialize).encode(msg)
    assert serialize(msg) == serialize(kept)
