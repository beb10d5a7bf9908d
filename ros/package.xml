<?xml version="1.0"?>
<!-- Makes this folder a ROS 1 package so roslaunch finds sracomp's nodes and launch files:
     export ROS_PACKAGE_PATH=$PWD/ros:$ROS_PACKAGE_PATH (from the repository root). -->
<package format="2">
  <name>sracomp</name>
  <version>0.1.0</version>
  <description>Human motion compensation for a supernumerary robotic arm: the compensation node,
    a simulated arm driver and a TF player of presets or MVNX files.</description>
  <maintainer email="dev@sracomp.invalid">sracomp developers</maintainer>
  <license>see the repository</license>
  <exec_depend>rospy</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
</package>
