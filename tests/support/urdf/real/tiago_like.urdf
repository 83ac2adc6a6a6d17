<?xml version="1.0" encoding="UTF-8"?>
<!-- A TIAGo/PR2-like mobile manipulator: base_footprint root, continuous wheel and caster
     joints (limits with effort/velocity only), a prismatic torso, a pan/tilt head, a 7-dof arm
     with rpy origins that are not multiples of 90 degrees, and a two-finger gripper whose
     right finger mimics the left one. The joints are NOT listed in depth-first order and some
     links are declared after the joints that use them. Written for kinegrad's tests. -->
<robot name="tiago_like">
  <material name="White"><color rgba="1 1 1 1"/></material>
  <material name="Black">
    <color rgba="0 0 0 1"/>
  </material>
  <link name="base_footprint"/>

  <!-- arm first (deepest), then the base -->
  <joint name="arm_1_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="arm_1_link"/>
    <origin xyz="0.15505 0.014 -0.151" rpy="0 0 -1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="2.748893571891069" effort="43.0" velocity="1.95"/>
  </joint>
  <joint name="arm_2_joint" type="revolute">
    <parent link="arm_1_link"/>
    <child link="arm_2_link"/>
    <origin xyz="0.125 0.0195 -0.031" rpy="-1.5707963267948966 0.0 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.0908307824964558" effort="43.0" velocity="1.95"/>
  </joint>
  <joint name="arm_3_joint" type="revolute">
    <parent link="arm_2_link"/>
    <child link="arm_3_link"/>
    <origin xyz="0.0895 0.0 -0.0015" rpy="-1.5707963267948966 0.0 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.5342917352885173" upper="1.5707963267948966" effort="26.0" velocity="2.35"/>
  </joint>
  <joint name="arm_4_joint" type="revolute">
    <parent link="arm_3_link"/>
    <child link="arm_4_link"/>
    <origin xyz="-0.02 -0.027 -0.222" rpy="-1.5707963267948966 -1.5707963267948966 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.39269908169872414" upper="2.356194490192345" effort="26.0" velocity="2.35"/>
  </joint>
  <joint name="arm_5_joint" type="revolute">
    <parent link="arm_4_link"/>
    <child link="arm_5_link"/>
    <origin xyz="-0.162 0.02 0.027" rpy="0.0 -1.5707963267948966 0.0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="3" velocity="1.95"/>
  </joint>
  <joint name="arm_6_joint" type="revolute">
    <parent link="arm_5_link"/>
    <child link="arm_6_link"/>
    <origin xyz="0 0 0.15" rpy="0.0 -1.5707963267948966 -1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="6.6" velocity="1.76"/>
  </joint>
  <joint name="arm_7_joint" type="revolute">
    <parent link="arm_6_link"/>
    <child link="arm_7_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0.0 1.5707963267948966"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="6.6" velocity="1.76"/>
  </joint>
  <joint name="arm_tool_joint" type="fixed">
    <parent link="arm_7_link"/>
    <child link="arm_tool_link"/>
    <origin xyz="0 0 0.046" rpy="1.5707963267948966 -1.5707963267948966 3.141592653589793"/>
  </joint>
  <!-- gripper: an oblique mount, right finger mimics the left one -->
  <joint name="gripper_joint" type="fixed">
    <parent link="arm_tool_link"/>
    <child link="gripper_link"/>
    <origin xyz="0.01 0 0" rpy="0.3 -0.2 0.1"/>
  </joint>
  <joint name="gripper_right_finger_joint" type="prismatic">
    <parent link="gripper_link"/>
    <child link="gripper_right_finger_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.045" effort="16" velocity="0.05"/>
    <calibration rising="0.0"/>
    <mimic joint="gripper_left_finger_joint" multiplier="1.0" offset="0.0"/>
  </joint>
  <joint name="gripper_left_finger_joint" type="prismatic">
    <parent link="gripper_link"/>
    <child link="gripper_left_finger_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.045" effort="16" velocity="0.05"/>
  </joint>

  <joint name="base_footprint_joint" type="fixed">
    <origin xyz="0 0 0.0762" rpy="0 0 0"/>
    <child link="base_link"/>
    <parent link="base_footprint"/>
  </joint>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 -0.2022 0.0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="6.0" velocity="1.0"/>
    <safety_controller k_velocity="10.0"/>
  </joint>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.2022 0.0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="6.0" velocity="1.0"/>
  </joint>
  <!-- caster: a continuous swivel with no <limit> at all, then a wheel with the default axis -->
  <joint name="caster_front_right_1_joint" type="continuous">
    <parent link="base_link"/>
    <child link="caster_front_right_1_link"/>
    <origin xyz="0.1695 -0.102 -0.0335" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="caster_front_right_2_joint" type="continuous">
    <parent link="caster_front_right_1_link"/>
    <child link="caster_front_right_2_link"/>
    <origin xyz="-0.016 0 -0.04" rpy="0 0 0"/>
  </joint>
  <joint name="torso_fixed_joint" type="fixed">
    <parent link="base_link"/>
    <child link="torso_fixed_link"/>
    <origin xyz="-0.062 0 0.193" rpy="0 0 0"/>
  </joint>
  <joint name="torso_lift_joint" type="prismatic">
    <parent link="torso_fixed_link"/>
    <child link="torso_lift_link"/>
    <origin xyz="0 0 0.597" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.35" effort="2000" velocity="0.07"/>
    <calibration rising="0.0" falling="0.0"/>
    <dynamics damping="1000" friction="0"/>
  </joint>
  <joint name="head_1_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="head_1_link"/>
    <origin xyz="0.182 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.309" upper="1.309" effort="5.197"	velocity="3.0"/>
  </joint>
  <joint name="head_2_joint" type="revolute">
    <parent link="head_1_link"/>
    <child link="head_2_link"/>
    <origin xyz="0.005 0 0.098" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0719" upper="0.7854" effort="2.77" velocity="3.0"/>
  </joint>
  <joint name="xtion_joint" type="fixed">
    <parent link="head_2_link"/>
    <child link="xtion_link"/>
    <origin xyz="0.066 0.0895 0" rpy="-1.5707963267948966 0.0 -1.5707963267948966"/>
  </joint>
  <joint name="xtion_optical_joint" type="fixed">
    <parent link="xtion_link"/>
    <child link="xtion_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.57079632679 0 -1.57079632679"/>
  </joint>

  <link name="base_link">
    <inertial>
      <origin xyz="-0.00000106 0.00000109 0.0000387" rpy="0 0 0"/>
      <mass value="28.26649"/>
      <inertia ixx="0.465408937" ixy="0.002160024" ixz="-0.001760255" iyy="0.483193291" iyz="-0.000655952" izz="0.550939703"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://tiago_like_description/meshes/base/base.stl"/></geometry>
      <material name="White"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder length="0.276" radius="0.265"/></geometry>
    </collision>
  </link>
  <link name="wheel_right_link">
    <visual><geometry><cylinder length="0.04" radius="0.0985"/></geometry><material name="Black"/></visual>
  </link>
  <link name="wheel_left_link">
    <visual><geometry><cylinder length="0.04" radius="0.0985"/></geometry><material name="Black"/></visual>
  </link>
  <link name="caster_front_right_1_link"/>
  <link name="caster_front_right_2_link"/>
  <link name="torso_fixed_link"/>
  <link name="torso_lift_link">
    <visual>
      <geometry><mesh filename="package://tiago_like_description/meshes/torso/torso_lift_with_arm.stl" scale="1 1 1"/></geometry>
      <material name="LightGrey_inline"><color rgba="0.7 0.7 0.7 1"/></material>
    </visual>
  </link>
  <link name="head_1_link"/>
  <link name="head_2_link"/>
  <link name="xtion_link"/>
  <link name="xtion_optical_frame"/>
  <link name="arm_1_link"/>
  <link name="arm_2_link"/>
  <link name="arm_3_link"/>
  <link name="arm_4_link"/>
  <link name="arm_5_link"/>
  <link name="arm_6_link"/>
  <link name="arm_7_link"/>
  <link name="arm_tool_link"/>
  <link name="gripper_link"><visual><geometry><box size="0.05 0.1 0.02"/></geometry></visual></link>
  <link name="gripper_left_finger_link"/>
  <link name="gripper_right_finger_link"/>

  <transmission name="wheel_right_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <actuator name="wheel_right_motor"><mechanicalReduction>1.0</mechanicalReduction></actuator>
    <joint name="wheel_right_joint"><hardwareInterface>hardware_interface/VelocityJointInterface</hardwareInterface></joint>
  </transmission>
  <gazebo reference="wheel_right_link"><mu1>1.0</mu1><mu2>1.0</mu2><kp>1000000.0</kp><kd>100.0</kd></gazebo>
</robot>
