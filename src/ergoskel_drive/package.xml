<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ergoskel_drive</name>
  <version>0.1.0</version>
  <description>Drive stage of ergoskel: a CiA 402 servo drive over CAN (canopen, python-can), and a simulated one to test against.</description>
  <maintainer email="dev@ergoskel.org">ergoskel developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>ergoskel_common</exec_depend>
  <exec_depend>ergoskel_motor_sim</exec_depend>
  <!-- canopen has no rosdep key: pip (requirements.txt) -->
  <exec_depend>python3-can</exec_depend>

  <test_depend>ergoskel_control</test_depend>
  <test_depend>ergoskel_runtime</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
