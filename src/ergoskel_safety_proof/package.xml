<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ergoskel_safety_proof</name>
  <version>0.1.0</version>
  <description>The safety proof: faults injected into every lift bag, and the supervisor's guarantees checked on every sample.</description>
  <maintainer email="dev@ergoskel.org">ergoskel developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ergoskel_control</exec_depend>
  <exec_depend>ergoskel_runtime</exec_depend>
  <exec_depend>ergoskel_drive</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>ergoskel_trials</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
