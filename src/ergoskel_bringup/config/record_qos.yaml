# QoS for `ros2 bag record --qos-profile-overrides-path`: a deep reliable queue for each
# output of the graph, so the recorder keeps every sample (ergoskel_common/ros_io.py).
/insole/right/forces:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/insole/right/cop:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/insole/right/load:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/estimation/hd:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/estimation/required_torque:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/control/spring_torque:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/control/torque_command:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/control/current_command:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/safety/motor_command:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/motor/joint_state:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/motor/electrical:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/estimation/bcf:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/estimation/bcf_assisted:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/estimation/load:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/tf:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/view/markers:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
# Latched, as robot_state_publisher offers them: the recorder must ask for the history.
/tf_static:
  history: keep_last
  depth: 1
  reliability: reliable
  durability: transient_local
/robot_description:
  history: keep_last
  depth: 1
  reliability: reliable
  durability: transient_local
