<?xml version="1.0"?>
<!--
  Tool "gripper" for the G1 wrist (urdf/README.md): the G1's two-finger parallel gripper (Blind Box Sorting).
  Root link tool_mount_link = the arm's <arm>_tool_mount_link (the tool-side face of the adapter plate on the
  F/T sensor, z out of the wrist); urdf/compose.py merges it there and prefixes every other name with "<arm>_".

  Figures: AgiBot's OmniPicker on the G1 (zmf2022/genie_sim, G1_omnipicker.urdf at ea237cb) carries its fingers
  on a four-bar linkage driven by one revolute joint (0 .. 0.785 rad) and puts the grasp centre 0.143 m from the
  flange face; its base weighs 0.236 kg and each finger's four links 0.090 kg. This model keeps what the tasks
  feel and straightens the linkage into what it approximates: two fingers sliding parallel on prismatic joints.
    housing  0.40 kg: motor, gearing, base and the linkage's driving links (0.236 + 2 x 0.08 kg), box
             0.09 x 0.08 x 0.09 m from the mount face, CoM at its centre (uniform box inertia)
    fingers  0.05 kg each: phalanx and rubber pad, box 0.02 (x) x 0.012 (y, thickness) x 0.09 (z) m
             (0.09 .. 0.18 m from the mount); its inner face is at y = +-q (q = the joint value): at q = 0
             both faces meet at the centre plane
    joints   gripper_finger_left_joint (axis +y) and gripper_finger_right_joint (axis -y), prismatic,
             0 .. 0.05 m each: opening (the distance between the pads) = q_left + q_right, 0 .. 0.10 m (max
             opening 0.10 m: a 66 mm can with 17 mm to spare on each side); effort 20 N per finger = the
             drive's force limit (the grasp force: a rigid can held by rubber pads, mu ~0.6, carries
             2 x 0.6 x 20 = 24 N, six times a full can's weight); velocity 0.1 m/s per finger (full stroke in
             0.5 s, a fast electric gripper)
  The fingers stay symmetric under the drive (the same set-point), so everything the sensor carries keeps its
  centre of mass on the axis at any opening: the tool inertial the firmware's gravity compensation uses is the
  housing + both fingers (firmware/kinematics/gen_kin_table.py; the inertia at q = 0).
  TCP: the grasp centre between the pads, 0.143 m from the mount (as the OmniPicker's center link), axes of the mount.
  Visual (the cameras): dark grey housing, black fingers.
-->
<robot name="tool_gripper">
  <link name="tool_mount_link"/>
  <link name="gripper_body_link">
    <inertial>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00048333" ixy="0" ixz="0" iyy="0.00054" iyz="0" izz="0.00048333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><box size="0.09 0.08 0.09"/></geometry>
      <material name="gripper_housing_grey"><color rgba="0.25 0.26 0.28 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><box size="0.09 0.08 0.09"/></geometry>
    </collision>
  </link>
  <link name="gripper_finger_left_link">
    <inertial>
      <origin xyz="0 0.006 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="3.435e-05" ixy="0" ixz="0" iyy="3.5417e-05" iyz="0" izz="2.2667e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0.006 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.012 0.09"/></geometry>
      <material name="gripper_finger_black"><color rgba="0.06 0.06 0.07 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0.006 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.012 0.09"/></geometry>
    </collision>
  </link>
  <link name="gripper_finger_right_link">
    <inertial>
      <origin xyz="0 -0.006 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="3.435e-05" ixy="0" ixz="0" iyy="3.5417e-05" iyz="0" izz="2.2667e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.006 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.012 0.09"/></geometry>
      <material name="gripper_finger_black"><color rgba="0.06 0.06 0.07 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 -0.006 0" rpy="0 0 0"/>
      <geometry><box size="0.02 0.012 0.09"/></geometry>
    </collision>
  </link>
  <link name="gripper_tcp_link"/>
  <joint name="gripper_body_joint" type="fixed">
    <parent link="tool_mount_link"/>
    <child link="gripper_body_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="gripper_finger_left_joint" type="prismatic">
    <parent link="gripper_body_link"/>
    <child link="gripper_finger_left_link"/>
    <origin xyz="0 0 0.135" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.05" effort="20" velocity="0.1"/>
  </joint>
  <joint name="gripper_finger_right_joint" type="prismatic">
    <parent link="gripper_body_link"/>
    <child link="gripper_finger_right_link"/>
    <origin xyz="0 0 0.135" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.05" effort="20" velocity="0.1"/>
  </joint>
  <joint name="gripper_tcp_joint" type="fixed">
    <parent link="gripper_body_link"/>
    <child link="gripper_tcp_link"/>
    <origin xyz="0 0 0.143" rpy="0 0 0"/>
  </joint>
</robot>
