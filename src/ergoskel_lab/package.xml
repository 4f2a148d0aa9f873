<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ergoskel_lab</name>
  <version>0.1.0</version>
  <description>Lab tools over lift bags: sensor calibration into a parameter file, validation against force plate and markers, the seed's experiments, and the PID gain tuner.</description>
  <maintainer email="dev@ergoskel.org">ergoskel developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ergoskel_common</exec_depend>
  <exec_depend>ergoskel_sensing</exec_depend>
  <exec_depend>ergoskel_estimation</exec_depend>
  <exec_depend>ergoskel_control</exec_depend>
  <exec_depend>ergoskel_motor_sim</exec_depend>
  <exec_depend>ergoskel_runtime</exec_depend>
  <exec_depend>ergoskel_safety_proof</exec_depend>
  <exec_depend>ergoskel_trials</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python-control-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- The tests also import ergoskel_cli, which depends on this package: declared, it
       makes a cycle colcon cannot order. `colcon test` runs with the workspace sourced. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
