<?xml version="1.0"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>tf2_msgs (TFMessage, TF2Error, FrameGraph.srv, LookupTransform.action), as ROS 2 Jazzy defines them. Built by sracomp (ros2/msgs/build.sh) for the ROS 2 Jazzy wheels from PyPI.</description>
  <maintainer email="dev@sracomp.example.org">sracomp developers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>action_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
