<!--
  A typical setup: the Xsens bridge (hrii-iit/xsens_mvn_ros) publishes the suit on TF, the
  sracomp node compensates, the arm's ros_control group velocity controller moves the arm.

    export ROS_PACKAGE_PATH=$PWD/ros:$ROS_PACKAGE_PATH && . .venv-ros/bin/activate
    roslaunch sracomp sracomp.launch                      # with the real bridge and arm
    roslaunch sracomp sracomp.launch play:=true sim_arm:=true preset:=sway   # no hardware

  Arguments: method (none, nbm, nbm_fb, rjm, ours, ours_nopred, hqp), robot (gen3lite, panda or
  a URDF path), mount (right | left), source (tf | link_states), world_frame, torso_frame,
  command_topic, config (a TOML file with a [controller] table), clearance (m kept from the
  wearer, in the posture and every step; empty: 0.08; 0: none), play (a TF player instead of
  the suit), preset, sim_arm (a simulated arm instead of the real driver).
-->
<launch>
  <arg name="method" default="rjm"/>
  <arg name="robot" default="gen3lite"/>
  <arg name="mount" default="right"/>
  <arg name="source" default="tf"/>
  <arg name="world_frame" default="world"/>
  <arg name="torso_frame" default="skeleton_t8"/>
  <arg name="command_topic" default="/joint_group_velocity_controller/command"/>
  <arg name="config" default=""/>
  <arg name="clearance" default=""/>
  <arg name="play" default="false"/>
  <arg name="preset" default="ud"/>
  <arg name="sim_arm" default="false"/>

  <node name="sracomp" pkg="sracomp" type="sracomp_node" output="screen" required="true">
    <param name="method" value="$(arg method)"/>
    <param name="robot" value="$(arg robot)"/>
    <param name="mount" value="$(arg mount)"/>
    <param name="source" value="$(arg source)"/>
    <param name="world_frame" value="$(arg world_frame)"/>
    <param name="torso_frame" value="$(arg torso_frame)"/>
    <param name="command_topic" value="$(arg command_topic)"/>
    <param name="config" value="$(arg config)"/>
    <param name="clearance" type="str" value="$(arg clearance)"/>
    <param name="timeout" value="0.1"/>
    <param name="rehome_after" value="2.0"/>
    <param name="still_time" value="1.0"/>
  </node>

  <node if="$(arg sim_arm)" name="sracomp_sim_driver" pkg="sracomp" type="sracomp_sim_driver"
        output="screen">
    <param name="robot" value="$(arg robot)"/>
    <param name="mount" value="$(arg mount)"/>
    <param name="clearance" type="str" value="$(arg clearance)"/>
    <param name="torso_frame" value="$(arg torso_frame)"/>
    <param name="command_topic" value="$(arg command_topic)"/>
  </node>

  <node if="$(arg play)" name="sracomp_tf_player" pkg="sracomp" type="sracomp_tf_player"
        output="screen">
    <param name="preset" value="$(arg preset)"/>
    <param name="world_frame" value="$(arg world_frame)"/>
    <param name="loop" value="true"/>
  </node>
</launch>
