<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ergoskel_trials</name>
  <version>0.1.0</version>
  <description>Where lift bags come from: the lift generator and its trial library, and the C3D importer for motion-capture recordings.</description>
  <maintainer email="dev@ergoskel.org">ergoskel developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ergoskel_common</exec_depend>
  <exec_depend>ergoskel_sensing</exec_depend>
  <exec_depend>ergoskel_runtime</exec_depend>
  <exec_depend>ergoskel_estimation</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- ezc3d (C3D import) has no rosdep key: pip install ezc3d (requirements.txt) -->

  <test_depend>python3-pytest</test_depend>
  <!-- The tests also import ergoskel_cli, which depends on this package: declared, it
       makes a cycle colcon cannot order. `colcon test` runs with the workspace sourced. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
