# QoS for `ros2 bag play --qos-profile-overrides-path`: the graph's inputs are 1 kHz streams
# whose every sample counts, so they are played reliably with a deep queue (as the nodes
# subscribe, ergoskel_common/ros_io.py).
/insole/right/voltage:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
/exo/joint_states:
  history: keep_last
  depth: 1000
  reliability: reliable
  durability: volatile
