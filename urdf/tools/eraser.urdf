<?xml version="1.0"?>
<!--
  Tool "eraser" for the G1 wrist (urdf/README.md). A whiteboard eraser on a short stem (Wiping Whiteboard Marks).
  Root link tool_mount_link = the arm's <arm>_tool_mount_link (the tool-side face of the adapter plate on the
  F/T sensor, z out of the wrist); urdf/compose.py merges it there and prefixes every other name with "<arm>_".
  Inertial: the parts below combined (parallel-axis theorem), expressed at the tool body's frame
  (= tool_mount_link):
    0.08 kg at (0, 0, 0.03): stem, cylinder r 0.015 m x 0.06 m
    0.12 kg at (0, 0, 0.075): eraser block with felt pad, box 0.15 x 0.05 x 0.03 m
  TCP: centre of the felt face, 0.09 m from the mount, its normal along +z
  Visual (the cameras): black stem, blue block, grey felt (the block's last 10 mm).
-->
<robot name="tool_eraser">
  <link name="tool_mount_link"/>
  <link name="eraser_body_link">
    <inertial>
      <origin xyz="0 0 0.057" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001597" ixy="0" ixz="0" iyy="0.0003597" iyz="0" izz="0.000259"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.06"/></geometry>
      <material name="eraser_stem_black"><color rgba="0.08 0.08 0.09 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <geometry><box size="0.15 0.05 0.02"/></geometry>
      <material name="eraser_body_blue"><color rgba="0.12 0.30 0.70 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0.085" rpy="0 0 0"/>
      <geometry><box size="0.15 0.05 0.01"/></geometry>
      <material name="eraser_felt_grey"><color rgba="0.30 0.30 0.30 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.06"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <geometry><box size="0.15 0.05 0.03"/></geometry>
    </collision>
  </link>
  <link name="eraser_tcp_link"/>
  <joint name="eraser_body_joint" type="fixed">
    <parent link="tool_mount_link"/>
    <child link="eraser_body_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="eraser_tcp_joint" type="fixed">
    <parent link="eraser_body_link"/>
    <child link="eraser_tcp_link"/>
    <origin xyz="0 0 0.09" rpy="0 0 0"/>
  </joint>
</robot>
