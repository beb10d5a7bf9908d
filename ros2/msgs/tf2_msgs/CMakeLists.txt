cmake_minimum_required(VERSION 3.21)
project(tf2_msgs)
# tf2_msgs/msg/TFMessage only (the message /tf and /tf_static carry), field for field the
# definition of ROS 2 Jazzy's tf2_msgs, so its type hash is the real one (tests/test_ros2_msgs.py).
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
include(${CMAKE_CURRENT_SOURCE_DIR}/../interfaces.cmake)
rosidl_generate_interfaces(${PROJECT_NAME} msg/TFMessage.msg DEPENDENCIES geometry_msgs)
sracomp_fix_wheel_include_dirs()
ament_export_dependencies(rosidl_default_runtime)
ament_package()
