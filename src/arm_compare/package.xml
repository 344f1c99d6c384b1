<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_compare</name>
  <version>0.1.0</version>
  <description>Comparison of predicted upper-limb motion (arm_optimizer) with observed trials (arm_mocap): normalised-time kinematics, performance time, counter-movement, controls against EMG, figures, report, and the compare_node.</description>
  <maintainer email="dev@example.com">arm suite developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>arm_interfaces</exec_depend>
  <exec_depend>arm_model</exec_depend>
  <exec_depend>arm_optimizer</exec_depend>
  <exec_depend>arm_mocap</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>arm_records</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>arm_optimizer</test_depend>
  <test_depend>mcap-ros2-support</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
