"""Topic names, frames and field layouts that the nodes, the replay and the bags share.

The full table, with types and units, is in ``bags/README.md``. This module
imports nothing from ROS so that the replay and the tests can use it anywhere.
"""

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
