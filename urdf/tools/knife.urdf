<?xml version="1.0"?>
<!--
  Tool "knife" for the G1 wrist (urdf/README.md). A kitchen knife in a holder, the blade along the tool axis (Cutting Cucumber).
  Root link tool_mount_link = the arm's <arm>_tool_mount_link (the tool-side face of the adapter plate on the
  F/T sensor, z out of the wrist); urdf/compose.py merges it there and prefixes every other name with "<arm>_".
  Inertial: the parts below combined (parallel-axis theorem), expressed at the tool body's frame
  (= tool_mount_link):
    0.13 kg at (0, 0, 0.055): holder and handle, cylinder r 0.014 m x 0.11 m
    0.09 kg at (0, 0, 0.185): steel blade, box 0.04 x 0.002 x 0.15 m
  TCP: middle of the cutting edge (blade face x = +0.02 m), 0.185 m from the mount; the knife cuts along +x
  Visual (the cameras): black handle, steel blade.
-->
<robot name="tool_knife">
  <link name="tool_mount_link"/>
  <link name="knife_body_link">
    <inertial>
      <origin xyz="0 0 0.108182" rpy="0 0 0"/>
      <mass value="0.22"/>
      <inertia ixx="0.00120501" ixy="0" ixz="0" iyy="0.00121698" iyz="0" izz="2.477e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.11"/></geometry>
      <material name="knife_handle_black"><color rgba="0.08 0.08 0.09 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0.185" rpy="0 0 0"/>
      <geometry><box size="0.04 0.002 0.15"/></geometry>
      <material name="knife_blade_steel"><color rgba="0.78 0.80 0.82 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.055" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.11"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.185" rpy="0 0 0"/>
      <geometry><box size="0.04 0.002 0.15"/></geometry>
    </collision>
  </link>
  <link name="knife_tcp_link"/>
  <joint name="knife_body_joint" type="fixed">
    <parent link="tool_mount_link"/>
    <child link="knife_body_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="knife_tcp_joint" type="fixed">
    <parent link="knife_body_link"/>
    <child link="knife_tcp_link"/>
    <origin xyz="0.02 0 0.185" rpy="0 0 0"/>
  </joint>
</robot>
