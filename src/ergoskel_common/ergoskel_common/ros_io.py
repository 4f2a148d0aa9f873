"""Messages of the ergoskel contract to and from plain numbers (rclpy glue).

QoS: every topic of the graph is a 1 kHz stream whose every sample counts
(the closed loop and the comparison with the replay need them all), so it is
RELIABLE with a deep KEEP_LAST queue: a slow node falls behind for a moment
instead of silently losing samples. VOLATILE: a late joiner gets no history.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped, Vector3Stamped, WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, PointCloud2, PointField
from sensor_msgs_py import point_cloud2
from std_msgs.msg import Header

STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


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


def cloud(t_ns: int, frame: str, field_names, rows: np.ndarray) -> PointCloud2:
    """A PointCloud2 of FLOAT64 fields, one point per row."""
    fields = [PointField(name=n, offset=8 * k, datatype=PointField.FLOAT64, count=1)
              for k, n in enumerate(field_names)]
    return point_cloud2.create_cloud(header(t_ns, frame), fields,
                                     np.asarray(rows, dtype=np.float64))


def cloud_columns(msg: PointCloud2, field_names) -> np.ndarray:
    """Fields of every point as float64 columns, shape (points, fields)."""
    return np.asarray(point_cloud2.read_points_numpy(msg, field_names=list(field_names)),
                      dtype=np.float64)
