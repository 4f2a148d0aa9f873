<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ergoskel_runtime</name>
  <version>0.1.0</version>
  <description>The ergoskel graph in one process: lift bags in, every signal, a summary and figures out; bag reading and writing, the report, replay comparison and fault injection.</description>
  <maintainer email="dev@ergoskel.org">ergoskel developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ergoskel_common</exec_depend>
  <exec_depend>ergoskel_sensing</exec_depend>
  <exec_depend>ergoskel_estimation</exec_depend>
  <exec_depend>ergoskel_control</exec_depend>
  <exec_depend>ergoskel_motor_sim</exec_depend>
  <exec_depend>ergoskel_view</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- zstandard and lz4 (MCAP chunk compression) have no rosdep key: pip install zstandard lz4 -->
  <!-- distributed (dask.distributed, for sweep.py's scheduler option) and threadpoolctl
       have no rosdep key: pip install them (requirements.txt). -->

  <!-- mcap (the tests' independent bag reader) has no rosdep key: pip install mcap -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>urdfdom_py</test_depend>
  <!-- The tests also import ergoskel_trials, ergoskel_safety_proof and ergoskel_cli, which
       depend on this package: declared, they make a cycle colcon cannot order, and
       `colcon build` stops. `colcon test` runs with the built workspace sourced. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
