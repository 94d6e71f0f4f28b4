<?xml version="1.0"?>
<!--
  Tool "peeler" for the G1 wrist (urdf/README.md). A Y-peeler clamped in a printed holder (Peeling Cucumber).
  Root link tool_mount_link = the arm's <arm>_tool_mount_link (the tool-side face of the adapter plate on the
  F/T sensor, z out of the wrist); urdf/compose.py merges it there and prefixes every other name with "<arm>_".
  Inertial: the parts below combined (parallel-axis theorem), expressed at the tool body's frame
  (= tool_mount_link):
    0.12 kg at (0, 0, 0.06): holder and handle, cylinder r 0.015 m x 0.12 m
    0.03 kg at (0, 0, 0.135): steel blade frame, box 0.07 x 0.006 x 0.03 m
  TCP: middle of the blade edge, 0.15 m from the mount; the edge runs along x, the tool presses along +z
  Visual (the cameras): orange printed holder, steel blade frame.
-->
<robot name="tool_peeler">
  <link name="tool_mount_link"/>
  <link name="peeler_body_link">
    <inertial>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.00028809" ixy="0" ixz="0" iyy="0.00030025" iyz="0" izz="2.584e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.12"/></geometry>
      <material name="peeler_holder_orange"><color rgba="0.90 0.45 0.10 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0.135" rpy="0 0 0"/>
      <geometry><box size="0.07 0.006 0.03"/></geometry>
      <material name="peeler_blade_steel"><color rgba="0.78 0.80 0.82 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.12"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.135" rpy="0 0 0"/>
      <geometry><box size="0.07 0.006 0.03"/></geometry>
    </collision>
  </link>
  <link name="peeler_tcp_link"/>
  <joint name="peeler_body_joint" type="fixed">
    <parent link="tool_mount_link"/>
    <child link="peeler_body_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="peeler_tcp_joint" type="fixed">
    <parent link="peeler_body_link"/>
    <child link="peeler_tcp_link"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
  </joint>
</robot>
