<?xml version="1.0"?>
<!-- KUKA LBR iiwa 14 R820, written for kinegrad from the arm's public kinematic
     parameters (joint offsets 0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155,
     0.081 m, media flange 0.045 m; limits +-170, 120, 170, 120, 170, 120, 175 deg).
     Visuals are simple primitives with one distinct colour per link.
     Root link: iiwa_link_0 (the world frame). End-effector: iiwa_link_ee. -->
<robot name="iiwa14">
  <material name="iiwa_base_black"><color rgba="0.15 0.15 0.15 1.0"/></material>
  <material name="iiwa_orange"><color rgba="1.0 0.42 0.04 1.0"/></material>
  <material name="iiwa_grey"><color rgba="0.62 0.62 0.64 1.0"/></material>
  <material name="iiwa_red"><color rgba="0.85 0.12 0.10 1.0"/></material>
  <material name="iiwa_green"><color rgba="0.15 0.70 0.25 1.0"/></material>
  <material name="iiwa_blue"><color rgba="0.12 0.35 0.85 1.0"/></material>
  <material name="iiwa_yellow"><color rgba="0.95 0.85 0.15 1.0"/></material>
  <material name="iiwa_purple"><color rgba="0.55 0.25 0.75 1.0"/></material>
  <material name="iiwa_cyan"><color rgba="0.10 0.80 0.85 1.0"/></material>

  <link name="iiwa_link_0">
    <visual>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.1575"/></geometry>
      <material name="iiwa_base_black"/>
    </visual>
  </link>
  <link name="iiwa_link_1">
    <visual>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.2025"/></geometry>
      <material name="iiwa_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.2025" rpy="0 0 0"/>
      <geometry><sphere radius="0.08"/></geometry>
      <material name="iiwa_orange"/>
    </visual>
  </link>
  <link name="iiwa_link_2">
    <visual>
      <origin xyz="0 0.10225 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2045"/></geometry>
      <material name="iiwa_grey"/>
    </visual>
  </link>
  <link name="iiwa_link_3">
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.2155"/></geometry>
      <material name="iiwa_red"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.2155" rpy="0 0 0"/>
      <geometry><sphere radius="0.075"/></geometry>
      <material name="iiwa_red"/>
    </visual>
  </link>
  <link name="iiwa_link_4">
    <visual>
      <origin xyz="0 0.09225 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.065" length="0.1845"/></geometry>
      <material name="iiwa_green"/>
    </visual>
  </link>
  <link name="iiwa_link_5">
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2155"/></geometry>
      <material name="iiwa_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.2155" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
      <material name="iiwa_blue"/>
    </visual>
  </link>
  <link name="iiwa_link_6">
    <visual>
      <origin xyz="0 0.0405 0" rpy="1.5707963267948966 0 0"/>
      <geometry><box size="0.11 0.11 0.081"/></geometry>
      <material name="iiwa_yellow"/>
    </visual>
  </link>
  <link name="iiwa_link_7">
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.045"/></geometry>
      <material name="iiwa_purple"/>
    </visual>
  </link>
  <link name="iiwa_link_ee">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="iiwa_cyan"/>
    </visual>
  </link>

  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="320" velocity="1.4835298641951802"/>
  </joint>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="320" velocity="1.4835298641951802"/>
  </joint>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="176" velocity="1.7453292519943295"/>
  </joint>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="176" velocity="1.3089969389957472"/>
  </joint>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" effort="110" velocity="2.2689280275926285"/>
  </joint>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="40" velocity="2.356194490192345"/>
  </joint>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" effort="40" velocity="2.356194490192345"/>
  </joint>
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
</robot>
