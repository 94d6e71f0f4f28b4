<?xml version="1.0"?>
<!--
  Tool "knife_ood" for the G1 wrist (urdf/README.md): the cut task's OOD knife, "a different knife" (paper Table III).
  The same holder as "knife" with another blade: shorter (110 instead of 160 mm of edge), taller (75 instead of
  60 mm: the edge 15 mm further from the mount, so the contact comes earlier than the firmware's knife TCP says)
  and duller (the scene's task.sharpness). The emulator mounts it; the firmware keeps the knife's configuration.
  Root link tool_mount_link = the arm's <arm>_tool_mount_link (the tool-side face of the adapter plate on the
  F/T sensor, z out of the wrist); urdf/compose.py merges it there and prefixes every other name with "<arm>_".
  Inertial: the parts below combined (parallel-axis theorem), expressed at the tool body's frame
  (= tool_mount_link):
    0.10 kg at (0, 0, 0.03): holder, cylinder r 0.014 m x 0.06 m
    0.13 kg at (0, 0, 0.0975): steel blade, box 0.002 x 0.11 x 0.075 m (thickness x edge length x height)
  TCP: middle of the cutting edge (the blade's +z face), 0.135 m from the mount; the edge runs along y (the knife slices along y), the blade presses along +z; the blade's plane is y-z (a cut lies in it)
  Visual (the cameras): black holder, steel blade.
-->
<robot name="tool_knife_ood">
  <link name="tool_mount_link"/>
  <link name="knife_ood_body_link">
    <inertial>
      <origin xyz="0 0 0.068152" rpy="0 0 0"/>
      <mass value="0.23"/>
      <inertia ixx="0.00048445" ixy="0" ixz="0" iyy="0.00035341" iyz="0" izz="0.00014093"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.06"/></geometry>
      <material name="knife_handle_black"><color rgba="0.08 0.08 0.09 1"/></material>
    </visual>
    <visual>
      <origin xyz="0 0 0.0975" rpy="0 0 0"/>
      <geometry><box size="0.002 0.11 0.075"/></geometry>
      <material name="knife_blade_steel"><color rgba="0.78 0.80 0.82 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.014" length="0.06"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.0975" rpy="0 0 0"/>
      <geometry><box size="0.002 0.11 0.075"/></geometry>
    </collision>
  </link>
  <link name="knife_ood_tcp_link"/>
  <joint name="knife_ood_body_joint" type="fixed">
    <parent link="tool_mount_link"/>
    <child link="knife_ood_body_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="knife_ood_tcp_joint" type="fixed">
    <parent link="knife_ood_body_link"/>
    <child link="knife_ood_tcp_link"/>
    <origin xyz="0 0 0.135" rpy="0 0 0"/>
  </joint>
</robot>
