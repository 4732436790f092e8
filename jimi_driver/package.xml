<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>jimi_driver</name>
  <version>0.1.0</version>
  <description>UDP motor-board driver and Vicon pose bridge for JIMI.</description>
  <maintainer email="jimi@example.org">JIMI team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>jimi_msgs</exec_depend>
  <exec_depend>jimi_common</exec_depend>
  <exec_depend>jimi_description</exec_depend>
  <exec_depend>jimi_hardware</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- no rosdep key: pyvicon-datastream (optional: the Vicon DataStream SDK source; pip) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>python3-yaml</test_depend>
  <test_depend>rosgraph_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
