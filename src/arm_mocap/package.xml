<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_mocap</name>
  <version>0.1.0</version>
  <description>Motion capture for the arm suite: NDI Optotrak/ODAU and C3D readers and writer, a synthetic subject in the thesis's protocol, segment kinematics, joint centres, planar angles and EMG envelopes (thesis chapter 5), rosbag2 MCAP conversion and the mocap_player node.</description>
  <maintainer email="dev@example.com">arm suite developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>arm_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>arm_records</exec_depend>
  <!-- arm-mocap synth with a criterion file: trials timed by its optimal motion -->
  <exec_depend>arm_optimizer</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pip only, no rosdep key (requirements.txt, with the reason): ezc3d (C3D files) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-matplotlib</test_depend>
  <test_depend>mcap-ros2-support</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
