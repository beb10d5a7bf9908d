<?xml version="1.0"?>
<!--
  Kinova Gen3 lite, 6-DoF, kinematics and approximate inertia only (no meshes).
  Written for sracomp from the published parameters of the arm:
    joint origins parent->child (xyz in m, rpy in rad), every axis z:
      J1 (0, 0, 0.12825; 0, 0, 0)       J2 (0, -0.03, 0.115; pi/2, 0, 0)
      J3 (0, 0.28, 0; -pi, 0, 0)        J4 (0, -0.14, 0.02; pi/2, 0, 0)
      J5 (0.0285, 0, 0.105; 0, pi/2, 0) J6 (-0.105, 0, 0.0285; 0, -pi/2, 0)
      tool frame 0.13 m along the last z.
    position limits +-2.76 rad (J1-J3), +-2.67 rad (J4-J6);
    velocity limits 1.6 rad/s (J1-J5), 3.2 rad/s (J6);
    link masses 1.15, 0.96, 1.18, 0.60, 0.53, 0.58 kg (about 5 kg in all).
  Assumptions (not published parameters, stated so nobody mistakes them for data):
    * each link's centre of mass is half-way along the offset to its child joint (the
      end-effector link: half-way to the tool frame);
    * each link's inertia is that of a solid rod of radius 0.04 m and the link's length,
      aligned with that offset;
    * effort limits (N m) are round values for a lightweight arm (30 for J1-J3, 10 for J4-J6),
      enough to hold the arm against gravity with these inertias (J2 needs about 15 N m with the
      arm horizontal); used only as torque limits in the physics simulation.
-->
<robot name="gen3lite">
  <link name="base_link"/>

  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 -0.015 0.0575" rpy="0 0 0"/>
      <mass value="1.15"/>
      <inertia ixx="0.00181365" ixy="0" ixz="0" iyy="0.00175671" iyz="0.000218271" izz="0.00097694"/>
    </inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.12825" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.76" upper="2.76" velocity="1.6" effort="30"/>
  </joint>

  <link name="arm_link">
    <inertial>
      <origin xyz="0 0.14 0" rpy="0 0 0"/>
      <mass value="0.96"/>
      <inertia ixx="0.006656" ixy="0" ixz="0" iyy="0.000768" iyz="0" izz="0.006656"/>
    </inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="shoulder_link"/>
    <child link="arm_link"/>
    <origin xyz="0 -0.03 0.115" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.76" upper="2.76" velocity="1.6" effort="30"/>
  </joint>

  <link name="forearm_link">
    <inertial>
      <origin xyz="0 -0.07 0.01" rpy="0 0 0"/>
      <mass value="1.18"/>
      <inertia ixx="0.00243867" ixy="0" ixz="0" iyy="0.000973893" iyz="0.000209253" izz="0.00240877"/>
    </inertial>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 0.28 0" rpy="-3.141592653589793 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.76" upper="2.76" velocity="1.6" effort="30"/>
  </joint>

  <link name="lower_wrist_link">
    <inertial>
      <origin xyz="0.01425 0 0.0525" rpy="0 0 0"/>
      <mass value="0.60"/>
      <inertia ixx="0.000807718" ixy="0" ixz="-8.89521e-05" iyy="0.000831862" iyz="0" izz="0.000504144"/>
    </inertial>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="forearm_link"/>
    <child link="lower_wrist_link"/>
    <origin xyz="0 -0.14 0.02" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.67" upper="2.67" velocity="1.6" effort="10"/>
  </joint>

  <link name="upper_wrist_link">
    <inertial>
      <origin xyz="-0.0525 0 0.01425" rpy="0 0 0"/>
      <mass value="0.53"/>
      <inertia ixx="0.000445327" ixy="0" ixz="7.85744e-05" iyy="0.000734812" iyz="0" izz="0.000713485"/>
    </inertial>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="lower_wrist_link"/>
    <child link="upper_wrist_link"/>
    <origin xyz="0.0285 0 0.105" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.67" upper="2.67" velocity="1.6" effort="10"/>
  </joint>

  <link name="end_effector_link">
    <inertial>
      <origin xyz="0 0 0.065" rpy="0 0 0"/>
      <mass value="0.58"/>
      <inertia ixx="0.00104883" ixy="0" ixz="0" iyy="0.00104883" iyz="0" izz="0.000464"/>
    </inertial>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="upper_wrist_link"/>
    <child link="end_effector_link"/>
    <origin xyz="-0.105 0 0.0285" rpy="0 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.67" upper="2.67" velocity="3.2" effort="10"/>
  </joint>

  <link name="tool_frame"/>
  <joint name="tool_frame_joint" type="fixed">
    <parent link="end_effector_link"/>
    <child link="tool_frame"/>
    <origin xyz="0 0 0.13" rpy="0 0 0"/>
  </joint>
</robot>
