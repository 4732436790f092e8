<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>jimi_control</name>
  <version>0.1.0</version>
  <description>Pinocchio + OSQP centroidal momentum balancing controller and HypoSEA torque control.</description>
  <maintainer email="jimi@example.org">JIMI team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>jimi_msgs</exec_depend>
  <exec_depend>jimi_common</exec_depend>
  <exec_depend>jimi_description</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- no rosdep key: osqp (pip, pinned in requirements/runtime.txt) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
