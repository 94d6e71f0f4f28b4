<?xml version="1.0"?>
<!--
  Tool "eraser_foam" for the G1 wrist (urdf/README.md): the OOD eraser of Wiping Whiteboard Marks (paper Table III,
  "Different Eraser"): a smaller, taller foam block on a longer stem. Against "eraser": footprint 110 x 45 mm
  instead of 150 x 50 mm (66 % of the area), pad face 25 mm further from the mount (contact comes earlier),
  and a softer pad (the scene's foam_pad material, half the felt's stiffness).
  Root link tool_mount_link = the arm's <arm>_tool_mount_link; urdf/compose.py merges it there.
  Inertial: the parts below combined (parallel-axis theorem), expressed at the tool body's frame:
    0.09 kg at (0, 0, 0.0375): stem, cylinder r 0.015 m x 0.075 m
    0.08 kg at (0, 0, 0.095): foam block, box 0.11 x 0.045 x 0.04 m
    m = 0.17 kg, c_z = (0.09 * 0.0375 + 0.08 * 0.095) / 0.17 = 0.06456 m
    stem about its CoM: ixx = iyy = m (3 r^2 + h^2) / 12 = 4.725e-5, izz = m r^2 / 2 = 1.0125e-5
    block about its CoM: ixx = m (y^2 + z^2) / 12 = 2.4167e-5, iyy = m (x^2 + z^2) / 12 = 9.1333e-5,
                         izz = m (x^2 + y^2) / 12 = 9.4167e-5
    parallel axis to c: 0.09 (0.02706)^2 + 0.08 (0.03044)^2 = 1.4003e-4 (on ixx, iyy)
    ixx = 4.725e-5 + 2.4167e-5 + 1.4003e-4 = 2.114e-4, iyy = 4.725e-5 + 9.1333e-5 + 1.4003e-4 = 2.786e-4,
    izz = 1.0125e-5 + 9.4167e-5 = 1.043e-4
  TCP: centre of the pad face, 0.115 m from the mount, its normal along +z
-->
<robot name="tool_eraser_foam">
  <link name="tool_mount_link"/>
  <link name="eraser_foam_body_link">
    <inertial>
      <origin xyz="0 0 0.06456" rpy="0 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.0002114" ixy="0" ixz="0" iyy="0.0002786" iyz="0" izz="0.0001043"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0375" rpy="0 0 0"/>
      <geometry><cylinder radius="0.015" length="0.075"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><box size="0.11 0.045 0.04"/></geometry>
    </collision>
  </link>
  <link name="eraser_foam_tcp_link"/>
  <joint name="eraser_foam_body_joint" type="fixed">
    <parent link="tool_mount_link"/>
    <child link="eraser_foam_body_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="eraser_foam_tcp_joint" type="fixed">
    <parent link="eraser_foam_body_link"/>
    <child link="eraser_foam_tcp_link"/>
    <origin xyz="0 0 0.115" rpy="0 0 0"/>
  </joint>
</robot>
