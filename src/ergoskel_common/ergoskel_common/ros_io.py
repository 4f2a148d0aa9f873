"""Messages of the ergoskel contract to and from plain numbers, and the graph's subscriptions
and publishers (rclpy glue).

QoS: every topic of the graph is a 1 kHz stream whose every sample counts
(the closed loop and the comparison with the replay need them all), so it is
RELIABLE with a deep KEEP_LAST queue: a slow node falls behind for a moment
instead of silently losing samples. Best effort (the sensor-data profile) would
make each lost datagram a stop: a sample missing one topic holds its join
(``sync.Joiner``) until the supervisor's watchdog finds the inputs stale and
ramps the motor to zero. KEEP_LAST, not KEEP_ALL: Cyclone DDS never blocks a
KEEP_LAST writer for a slow reader (only KEEP_ALL writers wait, up to the
reliability's max_blocking_time), so a slow subscriber (a recorder, a plot)
cannot stall the node publishing; it loses what it has not acknowledged 1000
samples (1 s) on. VOLATILE: a late joiner gets no history.

A node's stream callbacks take a sequence of messages, oldest first
(:func:`subscribe`): one from DDS, or every message queued in-process
(:class:`ergoskel_common.ros_executor.LocalDelivery`), and a stream whose DDS subscription
serves other streams of the process too (``Stream.sharing``) hands each message to
them after its own callback. Publishers refill one
message per topic (:class:`StampedPublisher`), publish it only to DDS
subscribers that are there, and hand it straight to the streams of nodes
composed into the same process. A stream from DDS is taken as its CDR bytes (rclpy's
serialized subscription, ``raw=True``) and read by ``wire`` in one ``struct`` call, where
rclpy would build a Python message field by field (``ERGOSKEL_STREAMS=rosidl`` takes
rclpy's messages instead, for the bench). Publishers publish rclpy's messages: bytes
(``Publisher.publish(bytes)``, which rmw_cyclonedds sends with ``dds_forwardcdr``) cost
no less per publish here and, published from the split graph's estimation, gave the
loop 70-130 watchdog ticks in every 10 s run and a p99 of 37-103 ms, against none and
4-7 ms with messages (bench/live_graph_bench.py, 25 Dec 2026; not yet understood).
Topic types stay common_interfaces': ``ros2 topic echo``, ``ros2 bag`` and Foxglove
read every topic as before. Both are found from a node's public lists of
subscriptions and publishers (:func:`streams_of`, :func:`stamped_publishers_of`):
composing needs rclpy's public API only, and sets nothing on rclpy's objects.
"""

from __future__ import annotations

import array
import functools
import os
import struct
import sys
import weakref

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState, PointCloud2, PointField
from sensor_msgs_py import point_cloud2
from std_msgs.msg import Header

from .wire import Wire

# 'cdr' (the default): streams from DDS are taken as CDR bytes and read by ``wire``;
# 'rosidl': as rclpy's message objects, for the bench to measure what ``wire`` saves.
STREAMS_ENV = 'ERGOSKEL_STREAMS'


def _streams_as_cdr() -> bool:
    choice = os.environ.get(STREAMS_ENV, 'cdr')
    if choice not in ('cdr', 'rosidl'):
        raise ValueError(f'{STREAMS_ENV}={choice!r}: expected cdr or rosidl')
    return choice == 'cdr'


STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)



class Stream:
    """One of a node's stream subscriptions: ``on_messages`` gets a sequence of messages."""

    def __init__(self, node, msg_type, topic: str, on_messages, qos: QoSProfile):
        self.msg_type, self.topic, self.on_messages, self.qos = msg_type, topic, on_messages, qos
        self.delivery = None  # the LocalDelivery of the node's process, once composed
        self.sharing: list[Stream] = []  # streams of composed nodes this one takes DDS for
        raw = _streams_as_cdr()
        self.wire = Wire(serialize_message, copy_message) if raw else None
        self.subscription = node.create_subscription(
            msg_type, topic, self.on_raw if raw else self.on_message, qos, raw=raw)

    def on_raw(self, raw: bytes) -> None:
        """A message from DDS as its CDR bytes: read by the stream's layout (``wire``), or
        by rclpy the first time and for a message of any other shape."""
        msg = self.wire.decode(raw)
        if msg is None:
            msg = deserialize_message(raw, self.msg_type)
            self.wire.learn(msg, raw)
        self.on_message(msg)

    def on_message(self, msg) -> None:
        """A message from DDS, to this stream and those sharing its subscription, in the
        order they were made; then what they published in-process is delivered."""
        delivery = self.delivery
        if delivery is None:
            self.on_messages((msg,))
            return
        batch = (msg,)
        delivery.hosting = True
        try:
            self.on_messages(batch)
            for other in self.sharing:
                other.on_messages(batch)
        finally:
            delivery.hosting = False
        if delivery.pending:
            delivery.deliver()


def subscribe(node, msg_type, topic: str, on_messages, qos: QoSProfile = STREAM_QOS) -> Stream:
    """Subscribe ``on_messages(messages)``: a sequence of messages, oldest first."""
    return Stream(node, msg_type, topic, on_messages, qos)


class StampedPublisher:
    """A publisher of one stamped message type that refills one message object per sample.

    Building a message costs more than publishing it (rosidl's constructors: a
    WrenchStamped built and published takes 30 us, refilled 11 us, and a sample
    makes 13), and ``publish`` has serialised the message when it returns, so one
    object serves every sample. Fill ``msg``, then :meth:`publish` it with its stamp.

    As rclcpp does with intra-process delivery, a message goes to DDS only when a
    subscriber is matched (a VOLATILE sample with none is dropped by DDS anyway,
    after costing its conversion), and to ``local``, the queues of streams in this
    process (``LocalDelivery``), as the object itself. A stream callback reads the
    messages it is given and keeps none (the nodes keep numbers), so the object is free
    to refill again once delivered: ``msg`` gives it back then, and a copy of it, with
    every field as published, only while a queue or anything else still holds it
    (CPython's reference count says so: 3-14 us a copy saved on most publishes).
    """

    def __init__(self, node, msg_type, topic: str, frame: str, qos: QoSProfile = STREAM_QOS):
        self.publisher = node.create_publisher(msg_type, topic, qos)
        self.topic, self.msg_type = topic, msg_type
        self.local: list[list] = []
        self.delivery = None  # the LocalDelivery that empties ``local``
        self._msg = msg_type()
        self._msg.header.frame_id = frame
        _STAMPED[id(self.publisher)] = self

    @property
    def msg(self):
        """The message to fill for the next publish."""
        msg = self._msg
        if _ALONE is None or sys.getrefcount(msg) > _ALONE:  # still queued, or kept
            msg = self._msg = copy_message(msg)
        return msg

    @msg.setter
    def msg(self, value) -> None:
        self._msg = value

    def publish(self, t_ns: int) -> None:
        msg = self.msg
        stamp = msg.header.stamp
        stamp.sec, stamp.nanosec = divmod(t_ns, 1_000_000_000)
        if self.publisher.get_subscription_count():
            self.publisher.publish(msg)
        if self.local:
            for queue in self.local:
                queue.append(msg)
            self.delivery.wake()


def _count_alone() -> int | None:
    """What ``sys.getrefcount`` says, in :attr:`StampedPublisher.msg`'s shape of code, of
    an object only its holder has (3 on CPython 3.11 and 3.12: the attribute, the local
    name, the call's argument); None where one more holder does not raise it (a Python
    that lends references), and every refill then copies."""
    class Holder:
        pass

    def count(holder) -> int:
        msg = holder.value
        return sys.getrefcount(msg)
    holder = Holder()
    holder.value = Holder()
    alone = count(holder)
    kept = [holder.value]
    more = count(holder)
    del kept
    return alone if more == alone + 1 else None


_ALONE = _count_alone()

# id of an rclpy Publisher -> its StampedPublisher, which holds it: the id is the live one's
_STAMPED: weakref.WeakValueDictionary = weakref.WeakValueDictionary()


def streams_of(node) -> list[Stream]:
    """The node's stream subscriptions (:func:`subscribe`), in the order made."""
    return [s.callback.__self__ for s in node.subscriptions
            if isinstance(getattr(s.callback, '__self__', None), Stream)]


def stamped_publishers_of(node) -> list[StampedPublisher]:
    """The node's stamped publishers (:class:`StampedPublisher`), in the order made."""
    return [_STAMPED[id(p)] for p in node.publishers if id(p) in _STAMPED]


_COPY_PLANS: dict = {}


def copy_message(msg):
    """A copy of a rosidl message whose nested messages are copies and whose other field
    values are shared: a node refills nested fields in place (``msg.wrench.force.z = f``)
    but assigns sequences whole, so this keeps what a node set once (frame, joint names, a
    cloud's layout) without copying a cloud's data.

    It copies every slot of the message's class, as ``copy.copy`` does (rosidl_python's
    messages keep their whole state in ``__slots__``), and skips rosidl's constructor,
    which builds and imports every nested default: 6-11 us a message here against
    36-64 us for the constructor given the fields, so a composed sample's copies cost
    tens of microseconds, not hundreds."""
    cls = type(msg)
    plan = _COPY_PLANS.get(cls)
    if plan is None:
        plan = _COPY_PLANS[cls] = tuple(
            (slot, hasattr(type(getattr(msg, slot)), 'get_fields_and_field_types'))
            for slot in cls.__slots__)
    new = cls.__new__(cls)
    for slot, nested in plan:
        value = getattr(msg, slot)
        setattr(new, slot, copy_message(value) if nested else value)
    return new


def stamp_ns(msg) -> int:
    """The header stamp of ``msg`` in nanoseconds."""
    s = msg.header.stamp
    return s.sec * 1_000_000_000 + s.nanosec


def header(t_ns: int, frame: str) -> Header:
    return Header(stamp=Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000),
                  frame_id=frame)


def wrench(t_ns: int, frame: str, force_z: float = 0.0, torque_x: float = 0.0) -> WrenchStamped:
    msg = WrenchStamped(header=header(t_ns, frame))
    msg.wrench.force.z = float(force_z)
    msg.wrench.torque.x = float(torque_x)
    return msg


def point(t_ns: int, frame: str, x: float = 0.0, y: float = 0.0) -> PointStamped:
    msg = PointStamped(header=header(t_ns, frame))
    msg.point.x, msg.point.y = float(x), float(y)
    return msg


def vector(t_ns: int, frame: str, x: float = 0.0, y: float = 0.0, z: float = 0.0
           ) -> Vector3Stamped:
    msg = Vector3Stamped(header=header(t_ns, frame))
    msg.vector.x, msg.vector.y, msg.vector.z = float(x), float(y), float(z)
    return msg


def joint_state(t_ns: int, frame: str, names, position, velocity, effort=()) -> JointState:
    return JointState(header=header(t_ns, frame), name=list(names),
                      position=[float(v) for v in position],
                      velocity=[float(v) for v in velocity], effort=[float(v) for v in effort])


def joint_values(msg: JointState, names) -> tuple[list[float], list[float]]:
    """Positions and velocities of ``names``, in that order, from a JointState."""
    idx = [msg.name.index(n) for n in names]
    return [msg.position[i] for i in idx], [msg.velocity[i] for i in idx]


@functools.lru_cache(maxsize=None)
def _layout(field_names: tuple) -> tuple[list, np.dtype]:
    fields = [PointField(name=n, offset=8 * k, datatype=PointField.FLOAT64, count=1)
              for k, n in enumerate(field_names)]
    _OWN_LAYOUTS[id(fields)] = list(field_names)
    return fields, point_cloud2.dtype_from_fields(fields)


# id of a field list _layout made (kept alive by its cache) -> its names: a cloud this
# process filled (handed over in-process) needs no check of its layout.
_OWN_LAYOUTS: dict[int, list] = {}


@functools.lru_cache(maxsize=None)
def _float64s(count: int) -> struct.Struct:
    return struct.Struct(f'<{count}d')


def _packed_float64(msg: PointCloud2) -> list | None:
    """The field names if ``msg`` is the layout :func:`cloud` writes (little-endian FLOAT64
    fields, packed), else None."""
    fields = msg.fields
    names = _OWN_LAYOUTS.get(id(fields))
    if names is None:
        if msg.is_bigendian or msg.point_step != 8 * len(fields):
            return None
        f8, names = PointField.FLOAT64, []
        for k, f in enumerate(fields):
            if f.datatype != f8 or f.count != 1 or f.offset != 8 * k:
                return None
            names.append(f.name)
    if len(msg.data) != 8 * len(names) * msg.width * msg.height:
        return None
    return names


def fill_cloud(msg: PointCloud2, field_names, rows) -> PointCloud2:
    """Make ``msg`` a PointCloud2 of FLOAT64 fields, one point per row: ``create_cloud``'s
    message, with the field layout made once (this runs once a sample on the 1 kHz path).

    ``rows``: a 2-D array, or a sequence of points each a sequence of floats (a node's one
    sample, packed without numpy)."""
    fields, dtype = _layout(tuple(field_names))
    if isinstance(rows, np.ndarray):
        data = np.ascontiguousarray(rows, dtype='<f8')
        n, raw = data.shape[0], data.tobytes()
    else:
        n = len(rows)
        raw = _float64s(n * len(fields)).pack(*[v for row in rows for v in row])
    if msg.fields is not fields:  # a refilled message keeps its layout: set it once
        msg.height, msg.fields, msg.is_bigendian = 1, fields, False
        msg.point_step, msg.is_dense = dtype.itemsize, False
    msg.width, msg.row_step = n, dtype.itemsize * n
    msg.data = array.array('B', raw)
    return msg


def cloud(t_ns: int, frame: str, field_names, rows: np.ndarray) -> PointCloud2:
    """A new PointCloud2 of FLOAT64 fields, one point per row (:func:`fill_cloud`)."""
    return fill_cloud(PointCloud2(header=header(t_ns, frame)), field_names, rows)


def cloud_columns(msg: PointCloud2, field_names) -> np.ndarray:
    """Fields of every point as float64 columns, shape (points, fields)."""
    names = _packed_float64(msg)
    if names is not None and all(n in names for n in field_names):
        table = np.frombuffer(msg.data, dtype='<f8').reshape(-1, len(names))
        return table[:, [names.index(n) for n in field_names]]
    return np.asarray(point_cloud2.read_points_numpy(msg, field_names=list(field_names)),
                      dtype=np.float64)


def cloud_values(msg: PointCloud2, field_names) -> list[tuple[float, ...]]:
    """Per field, its values over the points as floats: :func:`cloud_columns`' columns, for a
    node's one sample (a struct unpack of the packed layout; no numpy)."""
    names = _packed_float64(msg)
    if names is not None and all(n in names for n in field_names):
        flat = _float64s(len(msg.data) // 8).unpack(msg.data)
        return [flat[names.index(n)::len(names)] for n in field_names]
    return [tuple(c) for c in cloud_columns(msg, field_names).T.tolist()]
