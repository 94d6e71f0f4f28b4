<?xml version="1.0"?>
<!--
  Tool "knife" for the G1 wrist (urdf/README.md). A kitchen knife's blade in a holder that the wrist carries above it,
  as a hand holds a cleaver (Cutting Cucumber): the tool axis points into the board, the edge is horizontal across
  it, so the wrist cuts in the same comfortable posture it presses and wipes in (with the edge in line with a
  horizontal tool axis, the G1's right wrist cannot reach the board above the table).
  Root link tool_mount_link = the arm's <arm>_tool_mount_link (the tool-side face of the adapter plate on the
  F/T sensor, z out of the wrist); urdf/compose.py merges it there and prefixes every other name with "<arm>_".
  Inertial: the parts below combined (parallel-axis theorem), expressed at the tool body's frame
  (= tool_mount_link):
    0.10 kg at (0, 0, 0.03): holder, cylinder r 0.014 m x 0.06 m
    0.15 kg at (0, 0, 0.09): steel blade, box 0.002 x 0.16 x 0.06 m (thickness x edge length x height)
  TCP: middle of the cutting edge (the blade's +z face), 0.12 m from the mount; the edge runs along y (the knife
  slices along y), the blade presses along +z; the blade's plane is y-z (a cut lies in it)
  Visual (the cameras): black holder, steel blade.
-->
<robot name="tool_knife">
  <link name="tool_mount_link"/>
  <link name="knife_body_link">
    <inertial>
      <origin xyz="0 0 0.066" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.0006159" ixy="0" ixz="0" iyy="0.00029595" iyz="0" izz="0.00032985"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.06"/></geometry>
      <material name="knife_handle_black"><color rgba="0.08 0.08 0.09 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0.09" rpy="0 0 0"/>
      <geometry><box size="0.002 0.16 0.06"/></geometry>
      <material name="knife_blade_steel"><color rgba="0.78 0.80 0.82 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.06"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.09" rpy="0 0 0"/>
      <geometry><box size="0.002 0.16 0.06"/></geometry>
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
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
  </joint>
</robot>
