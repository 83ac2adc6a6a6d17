<?xml version="1.0"?>
<!-- A branching robot: a torso with two arms, a continuous wrist on the left arm
     and a parallel gripper whose second finger and a knuckle mimic the first finger.
     Joints are deliberately not in alphabetical order. -->
<robot name="tree_gripper">
  <link name="base"/>
  <link name="torso"/>
  <link name="left_upper"/>
  <link name="left_lower"/>
  <link name="left_wrist"/>
  <link name="right_upper"/>
  <link name="right_lower"/>
  <link name="palm"/>
  <link name="finger_a"/>
  <link name="finger_b"/>
  <link name="knuckle"/>
  <link name="head"/>
  <joint name="waist" type="revolute">
    <parent link="base"/><child link="torso"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="50" velocity="1"/>
  </joint>
  <joint name="z_left_shoulder" type="revolute">
    <parent link="torso"/><child link="left_upper"/>
    <origin xyz="0 0.2 0.4" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="50" velocity="1"/>
  </joint>
  <joint name="left_elbow" type="revolute">
    <parent link="left_upper"/><child link="left_lower"/>
    <origin xyz="0.3 0 0" rpy="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="1"/>
  </joint>
  <joint name="left_wrist_roll" type="continuous">
    <parent link="left_lower"/><child link="left_wrist"/>
    <origin xyz="0.25 0 0" rpy="0.1 0.2 0.3"/><axis xyz="1 0 0"/>
  </joint>
  <joint name="a_right_shoulder" type="revolute">
    <parent link="torso"/><child link="right_upper"/>
    <origin xyz="0 -0.2 0.4" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="50" velocity="1"/>
  </joint>
  <joint name="right_elbow" type="revolute">
    <parent link="right_upper"/><child link="right_lower"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="1"/>
  </joint>
  <joint name="right_palm" type="fixed">
    <parent link="right_lower"/><child link="palm"/>
    <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <joint name="finger_a_joint" type="prismatic">
    <parent link="palm"/><child link="finger_a"/>
    <origin xyz="0 0.02 0.05"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="5" velocity="0.1"/>
  </joint>
  <joint name="finger_b_joint" type="prismatic">
    <parent link="palm"/><child link="finger_b"/>
    <origin xyz="0 -0.02 0.05"/><axis xyz="0 1 0"/>
    <limit lower="-0.04" upper="0" effort="5" velocity="0.1"/>
    <mimic joint="finger_a_joint" multiplier="-1" offset="0"/>
  </joint>
  <joint name="knuckle_joint" type="revolute">
    <parent link="finger_a"/><child link="knuckle"/>
    <origin xyz="0 0 0.03"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="5" velocity="0.1"/>
    <mimic joint="finger_a_joint" multiplier="10" offset="0.1"/>
  </joint>
  <joint name="neck" type="continuous">
    <parent link="torso"/><child link="head"/>
    <origin xyz="0 0 0.6"/><axis xyz="0 0 1"/>
  </joint>
</robot>
