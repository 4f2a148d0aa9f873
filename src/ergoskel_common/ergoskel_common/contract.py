"""Topic names, frames and field layouts that the nodes, the replay and the bags share; which
node publishes, subscribes to, serves and calls what; and which nodes share a process.

The full table, with types and units, is in ``bags/README.md``. This module
imports nothing from ROS so that the replay and the tests can use it anywhere.
The SROS2 policy is generated from it (``ergoskel_common.security``), and a test
under ROS checks every node against :data:`NODES`.
"""

from typing import NamedTuple

MARKERS = ('RSHO', 'RASI', 'RPSI', 'RKNE', 'RANK', 'RFIN', 'RTOE', 'RHEE')
SENSOR_COUNT = 4
DEVICE_JOINTS = ('hip_flexion', 'torso_flexion')  # names in /exo/joint_states
MOTOR_JOINT_NAME = 'right_hip'

# Frames (bags/README.md).
MOCAP_FRAME = 'mocap'
FORCEPLATE_FRAME = 'forceplate'
INSOLE_FRAME = 'right_insole'
HIP_FRAME = 'right_hip'
L5S1_FRAME = 'l5s1'
WORLD_FRAME = 'world'  # REP 105: the ground, midway between the ankles

# PointCloud2 fields, all FLOAT64, one point per sensor.
VOLTAGE_POINT_FIELDS = ('x', 'y', 'z', 'voltage')
FORCE_POINT_FIELDS = ('x', 'y', 'z', 'force', 'saturated')
APPLIED_POINT_FIELDS = ('x', 'y', 'z', 'force')

# Inputs.
MARKER_TOPIC = '/mocap/markers/{}'
FORCEPLATE_WRENCH = '/forceplate/wrench'
FORCEPLATE_COP = '/forceplate/cop'
INSOLE_VOLTAGE = '/insole/right/voltage'
JOINT_STATES = '/exo/joint_states'
APPLIED_FORCES = '/calibration/applied_forces'  # the sensor-sweep bench's dynamometer

# Safety inputs: the user's emergency stop (std_msgs/Bool, true = stop) and re-arm
# (std_srvs/Trigger service).
ESTOP = '/safety/estop'
REARM_SERVICE = '/safety/rearm'
SAFETY_STATUS_NAME = 'ergoskel/safety'  # DiagnosticStatus.name on /diagnostics
DRIVE_STATUS_NAME = 'ergoskel/drive'    # ... of the CiA 402 drive's node

# Outputs.
INSOLE_FORCES = '/insole/right/forces'
INSOLE_COP = '/insole/right/cop'
INSOLE_LOAD = '/insole/right/load'
HD = '/estimation/hd'
REQUIRED_TORQUE = '/estimation/required_torque'
SPRING_TORQUE = '/control/spring_torque'
TORQUE_COMMAND = '/control/torque_command'
CURRENT_COMMAND = '/control/current_command'
SAFETY_COMMAND = '/safety/motor_command'
DIAGNOSTICS = '/diagnostics'
MOTOR_JOINT = '/motor/joint_state'
MOTOR_ELECTRICAL = '/motor/electrical'
BCF = '/estimation/bcf'
BCF_ASSISTED = '/estimation/bcf_assisted'
LOAD = '/estimation/load'

# What a viewer draws (ergoskel_view): the wearer's URDF (std_msgs/String, latched), its
# frames (tf2_msgs/TFMessage) and markers (visualization_msgs/MarkerArray).
ROBOT_DESCRIPTION = '/robot_description'
TF = '/tf'
TF_STATIC = '/tf_static'
VIEW_MARKERS = '/view/markers'

# Ground truth a generated trial carries (not an input of the graph).
TRUTH_L5S1 = '/truth/l5s1_moment'

# What every rclpy node has besides its own (rclpy 7, Jazzy): its log, its parameter events,
# the clock it follows with use_sim_time, and its parameter and type-description services.
PARAMETER_EVENTS = '/parameter_events'
ROSOUT = '/rosout'
CLOCK = '/clock'
NODE_SERVICES = tuple('~/' + s for s in (
    'describe_parameters', 'get_parameter_types', 'get_parameters', 'get_type_description',
    'list_parameters', 'set_parameters', 'set_parameters_atomically'))


class NodeInterfaces(NamedTuple):
    """What one node of the graph does on the ROS graph, besides every rclpy node's own."""

    package: str
    publishes: tuple = ()
    subscribes: tuple = ()
    serves: tuple = ()   # services it offers
    calls: tuple = ()    # services it calls
    managed: bool = False  # a lifecycle node: LIFECYCLE_SERVICES and LIFECYCLE_EVENTS too


NODES = {  # by node name, in the order a composed process makes them
    'insole': NodeInterfaces('ergoskel_sensing', publishes=(INSOLE_FORCES, INSOLE_LOAD),
                             subscribes=(INSOLE_VOLTAGE,)),
    'cop': NodeInterfaces('ergoskel_sensing', publishes=(INSOLE_COP,),
                          subscribes=(INSOLE_FORCES,)),
    'hd': NodeInterfaces('ergoskel_estimation', publishes=(HD,),
                         subscribes=(JOINT_STATES, INSOLE_COP, INSOLE_LOAD)),
    'required_torque': NodeInterfaces(
        'ergoskel_estimation',
        publishes=(REQUIRED_TORQUE, SPRING_TORQUE, TORQUE_COMMAND, BCF, BCF_ASSISTED, LOAD),
        subscribes=(HD, JOINT_STATES, INSOLE_LOAD, MOTOR_JOINT)),
    'view': NodeInterfaces(
        'ergoskel_view', publishes=(ROBOT_DESCRIPTION, TF, TF_STATIC, VIEW_MARKERS),
        subscribes=(HD, INSOLE_COP, LOAD, REQUIRED_TORQUE, SPRING_TORQUE, TORQUE_COMMAND,
                    JOINT_STATES, DIAGNOSTICS, PARAMETER_EVENTS),
        calls=('/required_torque/get_parameters',)),  # the wearer the estimate models
    # The PID reads the supervisor's command only to track its integrator; the motor obeys it.
    'pid': NodeInterfaces('ergoskel_control', publishes=(CURRENT_COMMAND,),
                          subscribes=(SAFETY_COMMAND, MOTOR_JOINT, TORQUE_COMMAND), managed=True),
    'safety': NodeInterfaces(
        'ergoskel_control', publishes=(SAFETY_COMMAND, DIAGNOSTICS),
        subscribes=(ESTOP, MOTOR_ELECTRICAL, CURRENT_COMMAND, INSOLE_VOLTAGE, INSOLE_FORCES,
                    INSOLE_LOAD, INSOLE_COP, JOINT_STATES, DIAGNOSTICS),
        serves=(REARM_SERVICE,), managed=True),
    'motor': NodeInterfaces('ergoskel_motor_sim', publishes=(MOTOR_JOINT, MOTOR_ELECTRICAL),
                            subscribes=(SAFETY_COMMAND,), managed=True),
    # The motor's stand-in on a device (the launch file's drive:=canopen): the motor's
    # topics, and its CiA 402 drive's faults and states on /diagnostics.
    'drive': NodeInterfaces('ergoskel_drive',
                            publishes=(MOTOR_JOINT, MOTOR_ELECTRICAL, DIAGNOSTICS),
                            subscribes=(SAFETY_COMMAND,), managed=True),
}
# What every managed (lifecycle) rclpy node has besides: its state services and events.
LIFECYCLE_SERVICES = tuple('~/' + s for s in (
    'change_state', 'get_available_states', 'get_available_transitions', 'get_state',
    'get_transition_graph'))
LIFECYCLE_EVENTS = '~/transition_event'

MANAGED = tuple(name for name, n in NODES.items() if n.managed)

# The node at the loop's end, by the launch file's ``drive:=``.
DRIVES = {'sim': 'motor', 'canopen': 'drive'}

# Which nodes share a process, by layout (the launch file's ``layout:=``) and process: a
# process of several nodes is an executable of ergoskel_bringup, a node alone its own.
ESTIMATION_NODES = ('insole', 'cop', 'hd', 'required_torque', 'view')
LOOP_NODES = ('pid', 'safety', 'motor')
LAYOUTS = {
    'composed': {'graph': ESTIMATION_NODES + LOOP_NODES},
    'split': {'estimation': ESTIMATION_NODES, 'loop': LOOP_NODES},
    'processes': {name: (name,) for name in ESTIMATION_NODES + LOOP_NODES},
}


def layout(name: str, drive: str = 'sim') -> dict:
    """Process -> its nodes, of layout ``name`` with ``drive``'s node at the loop's end: a
    process with the drive node in the motor's place is ``<process>_<drive>``
    (``graph_canopen``, ``loop_canopen``), or the drive node alone."""
    if name not in LAYOUTS:
        raise ValueError(f'no layout {name!r}; the layouts are {", ".join(LAYOUTS)}')
    if drive not in DRIVES:
        raise ValueError(f'no drive {drive!r}; the drives are {", ".join(DRIVES)}')
    end, out = DRIVES[drive], {}
    for process, nodes in LAYOUTS[name].items():
        if drive != 'sim' and 'motor' in nodes:
            nodes = tuple(end if n == 'motor' else n for n in nodes)
            process = end if process == 'motor' else f'{process}_{drive}'
        out[process] = nodes
    return out
