<?xml version="1.0"?>
<!-- Oblique, non-unit joint axes (normalised at load), a prismatic joint along an
     oblique axis, general rpy origins and a mimic of a mimic (composed to the master). -->
<robot name="oblique_prismatic">
  <link name="base"/>
  <link name="l1"/>
  <link name="l2"/>
  <link name="l3"/>
  <link name="l4"/>
  <link name="l5"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0.1 -0.05 0.2" rpy="0.3 -0.2 0.5"/><axis xyz="1 2 2"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="prismatic">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0.3 0.1" rpy="-0.7 0.4 0.1"/><axis xyz="0 -3 4"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="j3" type="continuous">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.2 0 -0.1" rpy="1.1 0.2 -0.4"/><axis xyz="-0.3 0.1 0.9"/>
  </joint>
  <joint name="j4" type="revolute">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0.05 0.15 0.2" rpy="0 0 0"/><axis xyz="0.5 0.5 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="j3" multiplier="0.5" offset="0.2"/>
  </joint>
  <joint name="j5" type="revolute">
    <parent link="l4"/><child link="l5"/>
    <origin xyz="0.1 0 0.1" rpy="0.2 0.3 0.4"/><axis xyz="0 0 2"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="j4" multiplier="-2" offset="0.1"/>
  </joint>
</robot>
