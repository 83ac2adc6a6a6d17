<?xml version="1.0"?>
<!-- A Kinova-Gen3-like arm (continuous joints with effort/velocity-only limits, origins with
     rpy written as 3.1416 / 1.5708 and tiny values like 2.1343E-17, not exact multiples of 90
     degrees) carrying a Robotiq-2F-85-like gripper: one actuated finger_joint and five mimic
     joints with multipliers -1 and 1, one of them a mimic of a mimic with an offset.
     Numbers in odd spellings (.5, +0.5, -0, 1e-3, tabs and newlines between them), an origin
     and an axis left out, large rpy angles. Written for kinegrad's tests. -->
<robot name="kinova_robotiq">
  <link name="base_link">
    <inertial>
      <origin xyz="-0.000648 -0.000166 0.084487" rpy="0 0 0"/>
      <mass value="1.697"/>
      <inertia ixx="0.004622" ixy="9E-06" ixz="6E-05" iyy="0.004495" iyz="9E-06" izz="0.002079"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://kortex_like/arms/gen3/7dof/meshes/base_link.STL"/></geometry>
      <material name=""><color rgba="0.75294 0.75294 0.75294 1"/></material>
    </visual>
  </link>
  <joint name="joint_1" type="continuous">
    <origin xyz="0 0 0.15643" rpy="3.1416 2.7629E-18 -4.9305E-36"/>
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.3963"/>
  </joint>
  <link name="shoulder_link"/>
  <joint name="joint_2" type="revolute">
    <origin xyz="0 0.005375 -0.12838" rpy="1.5708 2.1343E-17 -1.1102E-16"/>
    <parent link="shoulder_link"/>
    <child link="half_arm_1_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.41" upper="2.41" effort="39" velocity="1.3963"/>
  </joint>
  <link name="half_arm_1_link"/>
  <joint name="joint_3" type="continuous">
    <origin xyz="0 -0.21038 -0.006375" rpy="-1.5708 1.2326E-32 -2.9122E-16"/>
    <parent link="half_arm_1_link"/>
    <child link="half_arm_2_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.3963"/>
  </joint>
  <link name="half_arm_2_link"/>
  <joint name="joint_4" type="revolute">
    <origin xyz="0 0.006375 -0.21038" rpy="1.5708 -6.6954E-17 -1.6653E-16"/>
    <parent link="half_arm_2_link"/>
    <child link="forearm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.66" upper="2.66" effort="39" velocity="1.3963"/>
  </joint>
  <link name="forearm_link"/>
  <joint name="joint_5" type="continuous">
    <origin xyz="0 -0.20843 -0.006375" rpy="-1.5708 2.2204E-16 -6.373E-17"/>
    <parent link="forearm_link"/>
    <child link="spherical_wrist_1_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="9" velocity="1.2218"/>
  </joint>
  <link name="spherical_wrist_1_link"/>
  <joint name="joint_6" type="revolute">
    <origin xyz="0 0.00017505 -0.10593" rpy="1.5708 9.2076E-28 -8.2157E-15"/>
    <parent link="spherical_wrist_1_link"/>
    <child link="spherical_wrist_2_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.23" upper="2.23" effort="9" velocity="1.2218"/>
  </joint>
  <link name="spherical_wrist_2_link"/>
  <joint name="joint_7" type="continuous">
    <origin xyz="0 -0.10593 -0.00017505" rpy="-1.5708 -5.5511E-17 9.6396E-17"/>
    <parent link="spherical_wrist_2_link"/>
    <child link="bracelet_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="9" velocity="1.2218"/>
  </joint>
  <link name="bracelet_link"/>
  <joint name="end_effector" type="fixed">
    <origin xyz="0 0 -0.0615250000000001" rpy="3.14159265358979 1.09937075168372E-32 0"/>
    <parent link="bracelet_link"/>
    <child link="end_effector_link"/>
    <axis xyz="0 0 0"/>
  </joint>
  <link name="end_effector_link"/>
  <!-- an oddly-mounted camera: large and negative angles -->
  <joint name="camera_joint" type="fixed">
    <origin xyz="+0.5e-1 -0 .0275" rpy="12.566370614359172 -7.0 3.5"/>
    <parent link="bracelet_link"/>
    <child link="camera_link"/>
  </joint>
  <link name="camera_link"/>
  <!-- gripper mount: origin left out (identity) -->
  <joint name="robotiq_coupler_joint" type="fixed">
    <parent link="end_effector_link"/>
    <child link="robotiq_arg2f_base_link"/>
  </joint>
  <link name="robotiq_arg2f_base_link">
    <inertial>
      <origin xyz="8.625E-08 -4.6583E-06 0.03145" rpy="0 0 0"/>
      <mass value="0.22652"/>
      <inertia ixx="0.00020005" ixy="-4.2442E-10" ixz="-2.9069E-10" iyy="0.00017832" iyz="-3.4402E-08" izz="0.00013478"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://robotiq_like/meshes/collision/robotiq_arg2f_base_link.stl"/></geometry>
    </collision>
  </link>
  <!-- mimic joints are listed before their master -->
  <joint name="left_inner_finger_joint" type="revolute">
    <origin xyz="0 -0.0376 0.043" rpy="0 0 0"/>
    <parent link="left_outer_finger"/>
    <child link="left_inner_finger"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8757" upper="0.8757" effort="1000" velocity="2.0"/>
    <mimic joint="finger_joint" multiplier="-1" offset="0"/>
  </joint>
  <joint name="left_inner_knuckle_joint" type="revolute">
    <origin xyz="0 -0.0127 0.06142" rpy="0 0 3.141592653589793"/>
    <parent link="robotiq_arg2f_base_link"/>
    <child link="left_inner_knuckle"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.8757" effort="1000" velocity="2.0"/>
    <mimic joint="finger_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="finger_joint" type="revolute">
    <origin xyz="0 -0.0306011 0.054904" rpy="0 0 3.141592653589793"/>
    <parent link="robotiq_arg2f_base_link"/>
    <child link="left_outer_knuckle"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.8" effort="1000" velocity="2.0"/>
  </joint>
  <joint name="left_outer_finger_joint" type="fixed">
    <origin xyz="0 0.0315 -0.0041" rpy="0 0 0"/>
    <parent link="left_outer_knuckle"/>
    <child link="left_outer_finger"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="right_outer_knuckle_joint" type="revolute">
    <origin xyz="0 0.0306011 0.054904" rpy="0 0 0"/>
    <parent link="robotiq_arg2f_base_link"/>
    <child link="right_outer_knuckle"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.81" effort="1000" velocity="2.0"/>
    <mimic joint="finger_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="right_outer_finger_joint" type="fixed">
    <origin xyz="0 0.0315 -0.0041" rpy="0 0 0"/>
    <parent link="right_outer_knuckle"/>
    <child link="right_outer_finger"/>
  </joint>
  <joint name="right_inner_knuckle_joint" type="revolute">
    <origin xyz="0 0.0127 0.06142" rpy="0 0 0"/>
    <parent link="robotiq_arg2f_base_link"/>
    <child link="right_inner_knuckle"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8757" upper="0.8757" effort="1000" velocity="2.0"/>
    <mimic joint="right_outer_knuckle_joint" multiplier="1.0" offset="1e-3"/>
  </joint>
  <!-- default axis (1 0 0): <axis> left out; mimic of a mimic with a negative multiplier -->
  <joint name="right_inner_finger_joint" type="revolute">
    <origin xyz="0 -0.0376 0.043" rpy="0 0 0"/>
    <parent link="right_outer_finger"/>
    <child link="right_inner_finger"/>
    <limit lower="-0.8757" upper="0.8757" effort="1000" velocity="2.0"/>
    <mimic joint="right_inner_knuckle_joint" multiplier="-1.0" offset="+.5"/>
  </joint>
  <!-- an oblique prismatic tool slide and an <axis/> element without xyz (default axis) -->
  <joint name="tool_slide_joint" type="prismatic">
    <origin xyz="0.01	0.02
                 0.03" rpy="0.1	-0.2 0.3"/>
    <parent link="robotiq_arg2f_base_link"/>
    <child link="tool_slide"/>
    <axis xyz="0.3 -0.4 1.2"/>
    <limit lower="-0.05" upper=".05" effort="10" velocity="0.1"/>
  </joint>
  <joint name="tool_spin_joint" type="continuous">
    <origin xyz="0 0 0.01" rpy="0 0 0"/>
    <parent link="tool_slide"/>
    <child link="tool_spin"/>
    <axis/>
  </joint>
  <link name="tool_slide"/>
  <link name="tool_spin"/>
  <link name="left_outer_knuckle"/>
  <link name="left_outer_finger"/>
  <link name="left_inner_knuckle"/>
  <link name="left_inner_finger"/>
  <link name="right_outer_knuckle"/>
  <link name="right_outer_finger"/>
  <link name="right_inner_knuckle"/>
  <link name="right_inner_finger"/>
  <transmission name="finger_joint_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="finger_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="finger_joint_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <gazebo>
    <plugin filename="libroboticsgroup_gazebo_mimic_joint_plugin.so" name="mimic_robotiq_85_1">
      <joint>finger_joint</joint><mimicJoint>right_outer_knuckle_joint</mimicJoint><multiplier>1.0</multiplier>
    </plugin>
  </gazebo>
</robot>
