<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>jimi_bringup</name>
  <version>0.1.0</version>
  <description>Launching, configuration, the jimi command-line tool, recording and plotting.</description>
  <maintainer email="jimi@example.org">JIMI team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>jimi_msgs</exec_depend>
  <exec_depend>jimi_common</exec_depend>
  <exec_depend>jimi_description</exec_depend>
  <exec_depend>jimi_hardware</exec_depend>
  <exec_depend>jimi_driver</exec_depend>
  <exec_depend>jimi_estimator</exec_depend>
  <exec_depend>jimi_control</exec_depend>
  <exec_depend>jimi_sim</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>ros2cli</exec_depend>   <!-- `ros2 jimi <verb>` (its absence here is handled) -->
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- no rosdep key: foxglove-sdk (optional: `foxglove:=true` live view; pip) -->
  <!-- no rosdep key: mcap (tests read the recorded bags with it; pip) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>mcap-ros2-support</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
