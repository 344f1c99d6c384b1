cmake_minimum_required(VERSION 3.8)
project(arm_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)

# Every interface file under srv/ (and msg/, should one be added), relative to
# this folder as rosidl expects. CONFIGURE_DEPENDS re-globs on a rebuild.
file(GLOB interface_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/msg/*.msg"
  "${CMAKE_CURRENT_SOURCE_DIR}/srv/*.srv")
list(SORT interface_files)
if(NOT interface_files)
  message(FATAL_ERROR "arm_interfaces: no .msg/.srv files found")
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  ${interface_files}
  DEPENDENCIES builtin_interfaces std_msgs sensor_msgs trajectory_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
