"""The topic contract of a lift bag and of the graph's outputs: names, types, frames, fields.

Frames (all right-handed, metres):

* ``mocap`` and ``forceplate``: the lab; origin on the force-plate surface,
  X to the subject's right, Y anterior, Z up (the seed's axes).
* ``right_insole``: the sole of the right shoe; X forward from the heel edge.
* ``l5s1``: at L5/S1 (the pelvis-marker mean), axes parallel to the lab's.
* ``right_hip``: the device's right hip axis; X points right, so a positive
  ``torque.x`` extends the hip (lifts the torso).

Torques are per side of the device, positive extending. Angles are radians,
0 upright, positive flexion.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from ergoskel_common import contract as C
from ergoskel_view.markers import MARKERS as MARKER_SPECS, NAMESPACE
from ergoskel_view.skeleton import MOVING
from rosbags.typesys import Stores, get_typestore

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_T = TYPESTORE.types

MARKERS = C.MARKERS
SENSOR_COUNT = C.SENSOR_COUNT

POINT_STAMPED = 'geometry_msgs/msg/PointStamped'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'
VECTOR3_STAMPED = 'geometry_msgs/msg/Vector3Stamped'
JOINT_STATE = 'sensor_msgs/msg/JointState'
POINT_CLOUD2 = 'sensor_msgs/msg/PointCloud2'


@dataclasses.dataclass(frozen=True)
class Topic:
    """One topic: its type, frame, and the message fields that carry signals."""

    name: str
    msgtype: str
    frame: str
    fields: dict  # signal name -> field path in the message
    doc: str

    def prototype(self):
        """A message of this topic with every signal zero (the layout to encode into)."""
        return _PROTOTYPES[self.msgtype](self)

    @property
    def stamps(self) -> tuple[tuple[str, str], ...]:
        """(sec, nanosec) field paths of each stamp a message carries, all the sample's;
        the first is the one read back."""
        return (STAMP_FIELDS,)




def _header(frame):
    return _T['std_msgs/msg/Header'](_T['builtin_interfaces/msg/Time'](0, 0), frame)


def _point(topic):
    return _T[POINT_STAMPED](_header(topic.frame), _T['geometry_msgs/msg/Point'](0.0, 0.0, 0.0))


def _vector(topic):
    return _T[VECTOR3_STAMPED](_header(topic.frame),
                               _T['geometry_msgs/msg/Vector3'](0.0, 0.0, 0.0))


def _wrench(topic):
    v3 = _T['geometry_msgs/msg/Vector3']
    return _T[WRENCH_STAMPED](_header(topic.frame),
                              _T['geometry_msgs/msg/Wrench'](v3(0.0, 0.0, 0.0), v3(0.0, 0.0, 0.0)))


def _joint_state(topic):
    names = topic.joints
    z = np.zeros(len(names))
    return _T[JOINT_STATE](_header(topic.frame), list(names), z.copy(), z.copy(),
                           z.copy() if topic.has_effort else np.zeros(0))


def _cloud(topic):
    pf = _T['sensor_msgs/msg/PointField']
    names = topic.point_fields
    fields = [pf(n, 8 * k, pf.FLOAT64, 1) for k, n in enumerate(names)]
    step = 8 * len(names)
    return _T[POINT_CLOUD2](_header(topic.frame), 1, SENSOR_COUNT, fields, False, step,
                            step * SENSOR_COUNT, np.zeros(step * SENSOR_COUNT, np.uint8), True)


def transform(parent: str, child: str, xyz=(0.0, 0.0, 0.0), q=(0.0, 0.0, 0.0, 1.0),
              stamp_ns: int = 0):
    """A geometry_msgs/TransformStamped: ``child`` in ``parent``, m and a quaternion."""
    header = _T['std_msgs/msg/Header'](_T['builtin_interfaces/msg/Time'](
        *divmod(int(stamp_ns), 1_000_000_000)), parent)
    return _T['geometry_msgs/msg/TransformStamped'](header, child, _T[
        'geometry_msgs/msg/Transform'](_T['geometry_msgs/msg/Vector3'](*map(float, xyz)),
                                       _T['geometry_msgs/msg/Quaternion'](*map(float, q))))


def _tf(topic):
    return _T[TF_MESSAGE]([transform(parent, child) for parent, child in topic.frames])


def _marker(spec, k: int):
    g = _T['geometry_msgs/msg/Point']
    return _T['visualization_msgs/msg/Marker'](
        header=_header(spec.frame), ns=NAMESPACE, id=k, type=spec.kind, action=0,
        pose=_T['geometry_msgs/msg/Pose'](g(0.0, 0.0, 0.0),
                                          _T['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0)),
        scale=_T['geometry_msgs/msg/Vector3'](0.0, 0.0, 0.0),
        color=_T['std_msgs/msg/ColorRGBA'](*spec.rgb, 1.0),
        lifetime=_T['builtin_interfaces/msg/Duration'](0, 0), frame_locked=False,
        points=[g(0.0, 0.0, 0.0) for _ in range(spec.points)], colors=[], texture_resource='',
        texture=_T['sensor_msgs/msg/CompressedImage'](_header(''), '', np.zeros(0, np.uint8)),
        uv_coordinates=[], text='', mesh_resource='',
        mesh_file=_T['visualization_msgs/msg/MeshFile']('', np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False)


def _markers(topic):
    return _T[MARKER_ARRAY]([_marker(spec, k) for k, spec in enumerate(topic.specs)])


TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'
STRING = 'std_msgs/msg/String'
_PROTOTYPES = {POINT_STAMPED: _point, VECTOR3_STAMPED: _vector, WRENCH_STAMPED: _wrench,
               JOINT_STATE: _joint_state, POINT_CLOUD2: _cloud, TF_MESSAGE: _tf,
               MARKER_ARRAY: _markers}

STAMP_FIELDS = ('header.stamp.sec', 'header.stamp.nanosec')


@dataclasses.dataclass(frozen=True)
class JointTopic(Topic):
    joints: tuple = ()
    has_effort: bool = False


@dataclasses.dataclass(frozen=True)
class CloudTopic(Topic):
    point_fields: tuple = ()


def _stamps_of(sequence: str, count: int) -> tuple[tuple[str, str], ...]:
    """The stamp paths of each of ``count`` stamped messages in the field ``sequence``."""
    return tuple((f'{sequence}[{i}].header.stamp.sec', f'{sequence}[{i}].header.stamp.nanosec')
                 for i in range(count))


@dataclasses.dataclass(frozen=True)
class TfTopic(Topic):
    """TFMessage of fixed (parent, child) ``frames``; signals ``<child>.x`` .. ``<child>.qw``."""

    frames: tuple = ()

    @property
    def stamps(self):
        return _stamps_of('transforms', len(self.frames))


@dataclasses.dataclass(frozen=True)
class MarkerTopic(Topic):
    """MarkerArray of fixed markers (``specs``, ergoskel_view.markers.MarkerSpec)."""

    specs: tuple = ()

    @property
    def stamps(self):
        return _stamps_of('markers', len(self.specs))


_TRANSFORM = {'x': 'translation.x', 'y': 'translation.y', 'z': 'translation.z',
              'qx': 'rotation.x', 'qy': 'rotation.y', 'qz': 'rotation.z', 'qw': 'rotation.w'}


def _tf_fields(frames) -> dict:
    return {f'{child}.{k}': f'transforms[{i}].transform.{v}'
            for i, (_, child) in enumerate(frames) for k, v in _TRANSFORM.items()}


def _marker_fields(specs) -> dict:
    out = {}
    for i, spec in enumerate(specs):
        m = f'markers[{i}]'
        out.update({f'{spec.name}.{a}': f'{m}.pose.position.{a}' for a in 'xyz'})
        out.update({f'{spec.name}.s{a}': f'{m}.scale.{a}' for a in 'xyz'})
        out.update({f'{spec.name}.{c}': f'{m}.color.{c}' for c in 'rgba'})
        out.update({f'{spec.name}.p{j}{a}': f'{m}.points[{j}].{a}'
                    for j in range(spec.points) for a in 'xyz'})
    return out


def _cloud_fields(names: tuple, per_point: tuple) -> dict:
    """Signal ``<field><i>`` -> byte-array path of field ``<field>`` of point i."""
    step = 8 * len(names)
    return {f'{n}{i}': f'data[{i * step + 8 * names.index(n)}:f8]'
            for i in range(SENSOR_COUNT) for n in per_point}


def _xyz(prefix=''):
    return {f'{prefix}{a}': f'point.{a}' for a in 'xyz'}


# --- what a lab records and the exoskeleton senses -------------------------------------------

MARKER_TOPICS = {m: Topic(C.MARKER_TOPIC.format(m), POINT_STAMPED, C.MOCAP_FRAME, _xyz(),
                          f'Plug-in-Gait marker {m}, m') for m in MARKERS}
FORCEPLATE_WRENCH = Topic(
    C.FORCEPLATE_WRENCH, WRENCH_STAMPED, C.FORCEPLATE_FRAME,
    {**{f'f{a}': f'wrench.force.{a}' for a in 'xyz'},
     **{f'm{a}': f'wrench.torque.{a}' for a in 'xyz'}},
    'ground reaction on the right foot: force N, moment about the plate origin N.m')
FORCEPLATE_COP = Topic(C.FORCEPLATE_COP, POINT_STAMPED, C.FORCEPLATE_FRAME, _xyz(),
                       'centre of pressure on the plate surface, m')
_V_FIELDS = C.VOLTAGE_POINT_FIELDS
INSOLE_VOLTAGE = CloudTopic(
    C.INSOLE_VOLTAGE, POINT_CLOUD2, C.INSOLE_FRAME,
    {**_cloud_fields(_V_FIELDS, ('voltage',)), **_cloud_fields(_V_FIELDS, ('x',))},
    'the four FlexiForce sensors: position (m) and amplifier output (V)', point_fields=_V_FIELDS)
JOINT_STATES = JointTopic(
    C.JOINT_STATES, JOINT_STATE, C.HIP_FRAME,
    {'hip_flexion_rad': 'position[0]', 'torso_flexion_rad': 'position[1]',
     'hip_velocity_rad_s': 'velocity[0]', 'torso_velocity_rad_s': 'velocity[1]'},
    'device encoders: hip flexion (thigh cuff to back plate) and torso flexion from vertical '
    '(back-plate IMU), rad and rad/s', joints=C.DEVICE_JOINTS)

APPLIED_FORCES = CloudTopic(
    C.APPLIED_FORCES, POINT_CLOUD2, C.INSOLE_FRAME,
    {**_cloud_fields(C.APPLIED_POINT_FIELDS, ('force', 'x'))},
    'calibration bench: the dynamometer force pressed on each sensor, N',
    point_fields=C.APPLIED_POINT_FIELDS)

TRUTH_L5S1 = Topic(C.TRUTH_L5S1, WRENCH_STAMPED, C.L5S1_FRAME,
                   {'l5s1_moment_nm': 'wrench.torque.x', 'hand_load_n': 'wrench.force.z'},
                   'generated trials only: the true net L5/S1 moment of the lifter '
                   '(top-down inverse dynamics, both sides, extension positive) N.m, and the '
                   'vertical force the hands carry N')

INPUT_TOPICS = (*MARKER_TOPICS.values(), FORCEPLATE_WRENCH, FORCEPLATE_COP, INSOLE_VOLTAGE,
                JOINT_STATES)
REQUIRED_INPUTS = (INSOLE_VOLTAGE, JOINT_STATES)

# --- what the graph computes ------------------------------------------------------------------

_F_FIELDS = C.FORCE_POINT_FIELDS
INSOLE_FORCES = CloudTopic(
    C.INSOLE_FORCES, POINT_CLOUD2, C.INSOLE_FRAME,
    {**_cloud_fields(_F_FIELDS, ('force', 'saturated', 'x'))},
    'calibrated sensor forces (N) and saturation flags (1 = saturated)', point_fields=_F_FIELDS)
INSOLE_COP = Topic(C.INSOLE_COP, POINT_STAMPED, C.INSOLE_FRAME, {'cop_m': 'point.x'},
                   'COP along the sole from the heel edge (Eq. 8), m; NaN when unloaded')
INSOLE_LOAD = Topic(C.INSOLE_LOAD, WRENCH_STAMPED, C.INSOLE_FRAME,
                    {'total_force_n': 'wrench.force.z'},
                    'vertical foot force: sensor sum plus offset, N')
HD = Topic(C.HD, POINT_STAMPED, C.L5S1_FRAME, {'hd_m': 'point.y'},
           'predicted load position ahead of L5/S1 (Eq. 9): point.y = HD, m')
REQUIRED_TORQUE = Topic(C.REQUIRED_TORQUE, WRENCH_STAMPED, C.HIP_FRAME,
                        {'body_torque_nm': 'wrench.torque.x'},
                        'tau_1, hip moment one side must supply to hold trunk and load, N.m')
SPRING_TORQUE = Topic(C.SPRING_TORQUE, WRENCH_STAMPED, C.HIP_FRAME,
                      {'spring_torque_nm': 'wrench.torque.x'}, 'tau_2, torsion spring, N.m')
TORQUE_COMMAND = Topic(C.TORQUE_COMMAND, WRENCH_STAMPED, C.HIP_FRAME,
                       {'command_torque_nm': 'wrench.torque.x'},
                       'tau*, the motor torque setpoint, N.m')
CURRENT_COMMAND = Topic(C.CURRENT_COMMAND, VECTOR3_STAMPED, C.HIP_FRAME,
                        {'current_cmd_a': 'vector.x', 'torque_error_nm': 'vector.y'},
                        'PID output: vector.x = current command A, '
                        'vector.y = torque error it acted on N.m')
SAFETY_COMMAND = Topic(C.SAFETY_COMMAND, VECTOR3_STAMPED, C.HIP_FRAME,
                       {'safe_current_a': 'vector.x', 'plant_hip_velocity_rad_s': 'vector.y',
                        'hip_flexion_rad': 'vector.z'},
                       'the drive input the supervisor lets through: vector.x = current A, '
                       'vector.y = hip velocity the plant moves at rad/s, vector.z = hip '
                       'flexion rad')
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'
DIAGNOSTICS_TOPIC = C.DIAGNOSTICS
MOTOR_JOINT = JointTopic(C.MOTOR_JOINT, JOINT_STATE, C.HIP_FRAME,
                         {'hip_flexion_rad': 'position[0]', 'hip_velocity_rad_s': 'velocity[0]',
                          'joint_torque_nm': 'effort[0]'},
                         'the hip joint as the motor drives it: flexion rad, rad/s, '
                         'delivered torque N.m', joints=(C.MOTOR_JOINT_NAME,), has_effort=True)
MOTOR_ELECTRICAL = Topic(C.MOTOR_ELECTRICAL, VECTOR3_STAMPED, C.HIP_FRAME,
                         {'current_a': 'vector.x', 'voltage_v': 'vector.y',
                          'motor_speed_rad_s': 'vector.z'},
                         'vector.x = armature current A, vector.y = terminal voltage V, '
                         'vector.z = motor shaft speed rad/s')
BCF = Topic(C.BCF, WRENCH_STAMPED, C.L5S1_FRAME, {'bcf_n': 'wrench.force.z'},
            'back compressive force without the device (Eq. 1), N')
BCF_ASSISTED = Topic(C.BCF_ASSISTED, WRENCH_STAMPED, C.L5S1_FRAME,
                     {'bcf_assisted_n': 'wrench.force.z'},
                     'back compressive force with spring and motor, N')

LOAD = Topic(C.LOAD, VECTOR3_STAMPED, C.L5S1_FRAME,
             {'load_kg': 'vector.x', 'load_state': 'vector.y', 'load_acc_z': 'vector.z'},
             'load in the hands from the insole: vector.x = mass kg, vector.y = state '
             '(0 no load, 1 lifting, 2 holding), vector.z = its vertical acceleration m/s^2')

# --- what a viewer draws (ergoskel_view) -------------------------------------------------

TF = TfTopic(C.TF, TF_MESSAGE, '', _tf_fields(MOVING), 'the moving frames of the wearer: '
             'translation m, rotation quaternion (docs/view.md)', frames=MOVING)
VIEW_MARKERS = MarkerTopic(C.VIEW_MARKERS, MARKER_ARRAY, '', _marker_fields(MARKER_SPECS),
                           'COP, HD, the load, the hip torques and the supervisor, drawn',
                           specs=MARKER_SPECS)
VIEW_TOPICS = (TF, VIEW_MARKERS)
TF_STATIC_TOPIC = C.TF_STATIC          # once: tf2_msgs/msg/TFMessage of the fixed frames
ROBOT_DESCRIPTION_TOPIC = C.ROBOT_DESCRIPTION  # once: std_msgs/msg/String, the URDF

OUTPUT_TOPICS = (INSOLE_FORCES, INSOLE_COP, INSOLE_LOAD, HD, REQUIRED_TORQUE, SPRING_TORQUE,
                 TORQUE_COMMAND, CURRENT_COMMAND, SAFETY_COMMAND, MOTOR_JOINT, MOTOR_ELECTRICAL,
                 BCF, BCF_ASSISTED, LOAD)


def diagnostic(stamp_ns: int, level: int, message: str, values: dict):
    """A DiagnosticArray with the supervisor's one status (the /diagnostics convention)."""
    kv = _T['diagnostic_msgs/msg/KeyValue']
    status = _T['diagnostic_msgs/msg/DiagnosticStatus'](
        level, C.SAFETY_STATUS_NAME, message, C.HIP_FRAME,
        [kv(str(k), str(v)) for k, v in values.items()])
    stamp = _T['builtin_interfaces/msg/Time'](stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
    return _T[DIAGNOSTIC_ARRAY](_T['std_msgs/msg/Header'](stamp, ''), [status])
