<?xml version="1.0"?>
<!--
  Franka Emika Panda, 7-DoF, kinematics and approximate inertia only (no meshes), written for
  sracomp as the redundant example arm. Joint origins follow the modified (Craig) Denavit-Hartenberg
  table published in Franka's robot documentation (a, d, alpha):
    1 (0, 0.333, 0)  2 (0, 0, -pi/2)  3 (0, 0.316, pi/2)  4 (0.0825, 0, pi/2)
    5 (-0.0825, 0.384, -pi/2)  6 (0, 0, pi/2)  7 (0.088, 0, pi/2)  flange (0, 0.107, 0),
  i.e. origin xyz = (a, -d sin(alpha), d cos(alpha)), rpy = (alpha, 0, 0), axis z.
  Position and velocity limits and effort limits are the published ones.
  Assumptions: link masses are rounded values of the order reported by identification studies;
  each centre of mass is half-way to the child joint, inertia that of a rod of radius 0.06 m
  (a sphere of that radius where the offset is zero). Not for dynamics work beyond a demo.
-->
<robot name="panda">
  <link name="panda_link0"/>
  <link name="panda_link1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.97"/>
      <inertia ixx="0.0071568" ixy="0" ixz="0" iyy="0.0071568" iyz="0" izz="0.0071568"/>
    </inertial>
  </link>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
  </joint>
  <link name="panda_link2">
    <inertial>
      <origin xyz="0 -0.158 0" rpy="0 0 0"/>
      <mass value="0.646"/>
      <inertia ixx="0.00595698" ixy="0" ixz="0" iyy="0.0011628" iyz="0" izz="0.00595698"/>
    </inertial>
  </link>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87"/>
  </joint>
  <link name="panda_link3">
    <inertial>
      <origin xyz="0.04125 0 0" rpy="0 0 0"/>
      <mass value="3.23"/>
      <inertia ixx="0.005814" ixy="0" ixz="0" iyy="0.00473902" iyz="0" izz="0.00473902"/>
    </inertial>
  </link>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
  </joint>
  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.04125 0.192 0" rpy="0 0 0"/>
      <mass value="3.59"/>
      <inertia ixx="0.0474875" ixy="0.00881407" ixz="0" iyy="0.00835565" iyz="0" izz="0.0493811"/>
    </inertial>
  </link>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87"/>
  </joint>
  <link name="panda_link5">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.23"/>
      <inertia ixx="0.0017712" ixy="0" ixz="0" iyy="0.0017712" iyz="0" izz="0.0017712"/>
    </inertial>
  </link>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
  </joint>
  <link name="panda_link6">
    <inertial>
      <origin xyz="0.044 0 0" rpy="0 0 0"/>
      <mass value="1.67"/>
      <inertia ixx="0.003006" ixy="0" ixz="0" iyy="0.00258071" iyz="0" izz="0.00258071"/>
    </inertial>
  </link>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12"/>
  </joint>
  <link name="panda_link7">
    <inertial>
      <origin xyz="0 0 0.0535" rpy="0 0 0"/>
      <mass value="0.735"/>
      <inertia ixx="0.00136275" ixy="0" ixz="0" iyy="0.00136275" iyz="0" izz="0.001323"/>
    </inertial>
  </link>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
  </joint>
  <link name="panda_link8"/>
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
</robot>
