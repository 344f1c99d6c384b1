<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_model</name>
  <version>0.1.0</version>
  <description>Musculoskeletal arm models from linear graphs, their equations of motion, optimal-control prediction of arm motion, and the ROS 2 model server.</description>
  <maintainer email="dev@example.com">arm suite developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>arm_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>arm_records</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-sympy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>casadi-pip</exec_depend>
  <!-- pip only, no rosdep key (requirements.txt, with the reason): opensim (tests: the reference engine) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>ament_index_python</test_depend>
  <test_depend>python3-mujoco-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
