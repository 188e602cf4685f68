<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>jumper_sim</name>
  <version>0.1.0</version>
  <description>MuJoCo simulator of a Unitree Go2 on JumpER terrains: a pure simulation core (also used by the trainer) and a thin ROS 2 node, sim_node.</description>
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
  <!-- mujoco has no rosdep key: it comes from PyPI (requirements/lock.txt pins mujoco 4.0.1). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
