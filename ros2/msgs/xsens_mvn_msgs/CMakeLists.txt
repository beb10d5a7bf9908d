cmake_minimum_required(VERSION 3.21)
project(xsens_mvn_msgs)
# The interfaces of Xsens' ROS 2 bridge (xsens_mvn_ros2), field for field as it declares them.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/../interfaces.cmake)
rosidl_generate_interfaces(${PROJECT_NAME}
  msg/LinkState.msg
  msg/LinkStateArray.msg
  srv/LoadCalibrationPath.srv
  action/PerformCalibration.action
  DEPENDENCIES std_msgs geometry_msgs)
sracomp_fix_wheel_include_dirs()
ament_export_dependencies(rosidl_default_runtime)
ament_package()
