cmake_minimum_required(VERSION 3.21)
project(tf2_msgs)
# ROS 2 Jazzy's tf2_msgs, field for field its definitions: TFMessage (what /tf and /tf_static
# carry; its type hash is the real one, tests/test_ros2_live.py), TF2Error, the FrameGraph
# service and the LookupTransform action.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/../interfaces.cmake)
rosidl_generate_interfaces(${PROJECT_NAME}
  msg/TF2Error.msg
  msg/TFMessage.msg
  srv/FrameGraph.srv
  action/LookupTransform.action
  DEPENDENCIES builtin_interfaces geometry_msgs)
sracomp_fix_wheel_include_dirs()
ament_export_dependencies(rosidl_default_runtime)
ament_package()
