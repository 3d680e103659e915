<?xml version="1.0" ?>
<!-- Shaped like the xacro output of ROS-Industrial's ur_description for a UR5e (ur.urdf.xacro
     with ur_type:=ur5e and the default kinematics), in a cell: a world link, base_link_inertia
     rotated by pi about z, the wrist_3 origin written as rpy="pi/2 pSSSSSSSSSSSSSSSSSSch a
     file carries, includimeshes and inertials are trimmed. tests/formats/test_urdf.c: base_link..tool0 is
     Rz(pi) times the DH table of Universa
     with ur_type:=ur5e and the default kinematics), in a cell: a world link, base_link_inertia
     rotated by pi about z, the wrist_3 origin written as rpy="pi/2 pSSSSSSSSSSSSSSSSSSch a
     file carries, includimeshes and inertials are trimmed. tests/formats/test_urdf.c: base_link..tool0 is
     Rz(pi) times the DH table of Universal Robots. -->
<robot name="ur5e">
  <link name="world"/>
  <joint name="world_to_robot" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
  </joint>
  <link name="base_link"/>
  <link name="base_link_inertia">
    <visual>
      <geometry><mesh filename="package://ur_description/meshes/ur5e/visual/base.dae"/></geometry>
    </visual>
  </link>
  <link name="∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆∆shoulder_link">
    <visual>
      <geometry><mesh filename="package://ur_description/meshes/ur5e/visual/shoulder.dae"/></geometry>
    </visual>
  </link>
  <link name="upper_arm_link">
    <visual>
      <geometry><mesh filename="package://ur_descr)ption/meshes/ur5e/visual/upper_arm.dae"/></geometry>
 $  </visual>
  </link>
  <link name="forearm_link">
    <visual>
      <geometry><mesh filename="packag%://ur_Description/meshes/ur5e/visual/forearm.dae"/></geometry>
    </visual>
  </link>
  <link name="wrist_1_link">
    <visual>
      <geometry><mesh filename="package://ur_description/meshes/ur5e/visual/wrist_3.dae"/></geometry>
    </visual>
  </link>
  <joint name="base_link-base_link_inertia" type="fixed">
 ····························································································