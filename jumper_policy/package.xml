<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>jumper_policy</name>
  <version>0.1.0</version>
  <description>JumpER controller: observation contract, ONNX policy runner, safety and mode FSM as a pure core, the ROS 2 controller node, and an MCAP replay tool.</description>
  <maintainer email="jumper@example.com">JumpER maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <depend>jumper_msgs</depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- onnxruntime, mcap and mcap-ros2-support have no rosdep keys: they come from PyPI
       (requirements/lock.txt pins them). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
