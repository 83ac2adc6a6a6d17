<?xml version="1.0" ?>
<!-- A Baxter-like two-arm robot: the root link `base` is declared last, arms mounted at
     +-45 degrees, origins with pi/2 written to 11-13 digits, a head pan joint, electric grippers
     whose second finger mimics the first with multiplier -1. Written for kinegrad's tests. -->
<robot name="baxter_like">
  <joint name="right_arm_mount" type="fixed"><parent link="torso"/><child link="right_arm_mount"/><origin rpy="0 0 -0.7854" xyz="0.024645 -0.219645 0.118588"/></joint>
  <link name="right_arm_mount"/>
  <joint name="right_s0" type="revolute"><origin rpy="0 0 0" xyz="0.055695 0 0.011038"/><axis xyz="0 0 1"/><parent link="right_arm_mount"/><child link="right_upper_shoulder"/><limit effort="50.0" lower="-1.70167993878" upper="1.70167993878" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="right_upper_shoulder"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="right_s1" type="revolute"><origin rpy="-1.570796326795 0 0" xyz="0.069 0 0.27035"/><axis xyz="0 0 1"/><parent link="right_upper_shoulder"/><child link="right_lower_shoulder"/><limit effort="50.0" lower="-2.147" upper="1.047" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="right_lower_shoulder"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="right_e0" type="revolute"><origin rpy="1.570796326795 0 1.570796326795" xyz="0.102 0 0"/><axis xyz="0 0 1"/><parent link="right_lower_shoulder"/><child link="right_upper_elbow"/><limit effort="50.0" lower="-3.05417993878" upper="3.05417993878" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="right_upper_elbow"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="right_e1" type="revolute"><origin rpy="-1.57079632679 -1.57079632679 0" xyz="0.069 0 0.26242"/><axis xyz="0 0 1"/><parent link="right_upper_elbow"/><child link="right_lower_elbow"/><limit effort="50.0" lower="-0.05" upper="2.618" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="right_lower_elbow"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="right_w0" type="revolute"><origin rpy="1.5707963267948966 0 1.5707963267948966" xyz="0.10359 0 0"/><axis xyz="0 0 1"/><parent link="right_lower_elbow"/><child link="right_upper_forearm"/><limit effort="50.0" lower="-3.059" upper="3.059" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="right_upper_forearm"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="right_w1" type="revolute"><origin rpy="-1.5707963267949 -1.5707963267949 0" xyz="0.01 0 0.2707"/><axis xyz="0 0 1"/><parent link="right_upper_forearm"/><child link="right_lower_forearm"/><limit effort="50.0" lower="-1.57079632679" upper="2.094" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="right_lower_forearm"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="right_w2" type="revolute"><origin rpy="1.5707963267948966 0 1.5707963267948966" xyz="0.115975 0 0"/><axis xyz="0 0 1"/><parent link="right_lower_forearm"/><child link="right_wrist"/><limit effort="50.0" lower="-3.059" upper="3.059" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="right_wrist"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="right_hand" type="fixed"><origin rpy="0 0 0" xyz="0 0 0.11355"/><parent link="right_wrist"/><child link="right_hand"/></joint>
  <link name="right_hand"><visual><origin rpy="0 0 0" xyz="0 0 -0.0232"/><geometry><cylinder length="0.0464" radius="0.04"/></geometry><material name="darkgray"/></visual></link>
  <joint name="right_gripper_r_finger_joint" type="prismatic"><origin rpy="0 0 0" xyz="0 -0.0015 0.02"/><axis xyz="0 1 0"/><parent link="right_hand"/><child link="right_gripper_r_finger"/><limit effort="20.0" lower="-0.0095" upper="0.0095" velocity="5.0"/><mimic joint="right_gripper_l_finger_joint" multiplier="-1.0"/></joint>
  <joint name="right_gripper_l_finger_joint" type="prismatic"><origin rpy="0 0 0" xyz="0 0.0015 0.02"/><axis xyz="0 1 0"/><parent link="right_hand"/><child link="right_gripper_l_finger"/><limit effort="20.0" lower="-0.0095" upper="0.0095" velocity="5.0"/></joint>
  <link name="right_gripper_r_finger"/>
  <link name="right_gripper_l_finger"/>
  <joint name="left_arm_mount" type="fixed"><parent link="torso"/><child link="left_arm_mount"/><origin rpy="0 0 0.7854" xyz="0.024645 0.219645 0.118588"/></joint>
  <link name="left_arm_mount"/>
  <joint name="left_s0" type="revolute"><origin rpy="0 0 0" xyz="0.055695 0 0.011038"/><axis xyz="0 0 1"/><parent link="left_arm_mount"/><child link="left_upper_shoulder"/><limit effort="50.0" lower="-1.70167993878" upper="1.70167993878" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="left_upper_shoulder"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="left_s1" type="revolute"><origin rpy="-1.570796326795 0 0" xyz="0.069 0 0.27035"/><axis xyz="0 0 1"/><parent link="left_upper_shoulder"/><child link="left_lower_shoulder"/><limit effort="50.0" lower="-2.147" upper="1.047" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="left_lower_shoulder"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="left_e0" type="revolute"><origin rpy="1.570796326795 0 1.570796326795" xyz="0.102 0 0"/><axis xyz="0 0 1"/><parent link="left_lower_shoulder"/><child link="left_upper_elbow"/><limit effort="50.0" lower="-3.05417993878" upper="3.05417993878" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="left_upper_elbow"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="left_e1" type="revolute"><origin rpy="-1.57079632679 -1.57079632679 0" xyz="0.069 0 0.26242"/><axis xyz="0 0 1"/><parent link="left_upper_elbow"/><child link="left_lower_elbow"/><limit effort="50.0" lower="-0.05" upper="2.618" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="left_lower_elbow"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="left_w0" type="revolute"><origin rpy="1.5707963267948966 0 1.5707963267948966" xyz="0.10359 0 0"/><axis xyz="0 0 1"/><parent link="left_lower_elbow"/><child link="left_upper_forearm"/><limit effort="50.0" lower="-3.059" upper="3.059" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="left_upper_forearm"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="left_w1" type="revolute"><origin rpy="-1.5707963267949 -1.5707963267949 0" xyz="0.01 0 0.2707"/><axis xyz="0 0 1"/><parent link="left_upper_forearm"/><child link="left_lower_forearm"/><limit effort="50.0" lower="-1.57079632679" upper="2.094" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="left_lower_forearm"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="left_w2" type="revolute"><origin rpy="1.5707963267948966 0 1.5707963267948966" xyz="0.115975 0 0"/><axis xyz="0 0 1"/><parent link="left_lower_forearm"/><child link="left_wrist"/><limit effort="50.0" lower="-3.059" upper="3.059" velocity="1.5"/><dynamics damping="0.7" friction="0.0"/></joint>
  <link name="left_wrist"><inertial><origin rpy="0 0 0" xyz="0.01 -0.002 0.05"/><mass value="3.2"/><inertia ixx="0.017" ixy="-1e-4" ixz="-0.0012" iyy="0.016" iyz="2.5e-4" izz="0.0094"/></inertial></link>
  <joint name="left_hand" type="fixed"><origin rpy="0 0 0" xyz="0 0 0.11355"/><parent link="left_wrist"/><child link="left_hand"/></joint>
  <link name="left_hand"><visual><origin rpy="0 0 0" xyz="0 0 -0.0232"/><geometry><cylinder length="0.0464" radius="0.04"/></geometry><material name="darkgray"/></visual></link>
  <joint name="left_gripper_r_finger_joint" type="prismatic"><origin rpy="0 0 0" xyz="0 -0.0015 0.02"/><axis xyz="0 1 0"/><parent link="left_hand"/><child link="left_gripper_r_finger"/><limit effort="20.0" lower="-0.0095" upper="0.0095" velocity="5.0"/><mimic joint="left_gripper_l_finger_joint" multiplier="-1.0"/></joint>
  <joint name="left_gripper_l_finger_joint" type="prismatic"><origin rpy="0 0 0" xyz="0 0.0015 0.02"/><axis xyz="0 1 0"/><parent link="left_hand"/><child link="left_gripper_l_finger"/><limit effort="20.0" lower="-0.0095" upper="0.0095" velocity="5.0"/></joint>
  <link name="left_gripper_r_finger"/>
  <link name="left_gripper_l_finger"/>
  <joint name="head_pan" type="revolute"><origin rpy="0 0 0" xyz="0.06 0 0.686"/><axis xyz="0 0 1"/><parent link="torso"/><child link="head"/><limit effort="50000" lower="-1.3963" upper="1.3963" velocity="10000"/></joint>
  <link name="head"><visual><geometry><mesh filename="package://baxter_like/meshes/head/H0.DAE" scale=".001 .001 .001"/></geometry><material name="darkgray"/></visual></link>
  <joint name="torso_t0" type="fixed"><origin rpy="0 0 0" xyz="0 0 0"/><parent link="base"/><child link="torso"/></joint>
  <link name="torso"><collision><origin rpy="0 0 0" xyz="0 0 0.3"/><geometry><box size="0.3 0.4 0.6"/></geometry></collision></link>
  <material name="darkgray"><color rgba=".2 .2 .2 1"/></material>
  <link name="base"/>
</robot>
