<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>jimi_hardware</name>
  <version>0.1.0</version>
  <description>JIMI's hardware contract, shared by the driver and the simulator: the motor-board wire protocol and replaceable codecs, the boards file, the board-side safety layer, the emulated board core, and the Vicon Tracker stream with its frame map.</description>
  <maintainer email="jimi@example.org">JIMI team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
