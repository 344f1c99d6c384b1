<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>arm_records</name>
  <version>0.1.0</version>
  <description>The one owner of the suite's record formats (no ROS imports): every topic name and message type, the rosbags type store (ROS 2 Jazzy with arm_interfaces/msg/MotionComparison), exact stamp arithmetic, Float64MultiArray layouts.</description>
  <maintainer email="dev@example.com">arm suite developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
