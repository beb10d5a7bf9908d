<?xml version="1.0"?>
<package format="3">
  <name>xsens_mvn_msgs</name>
  <version>1.0.0</version>
  <description>The message, service and action types of Xsens' ROS 2 MVN bridge. Built by sracomp (ros2/msgs/build.sh) for the ROS 2 Jazzy wheels from PyPI.</description>
  <maintainer email="dev@sracomp.example.org">sracomp developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>action_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
