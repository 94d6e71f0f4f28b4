<?xml version="1.0"?>
<!--
  AgiBot G1 upper body for TAO-Force HIL: fixed torso, two 7-DoF arms, a 6-axis F/T sensor frame and a tool
  mount frame at each wrist. The single source of truth for every number of the arm (see urdf/README.md).

  Kinematics (joint origins, axes, limits, efforts, velocities) are the G1's published figures
  (zmf2022/genie_sim base_utils/IK-SDK/G1_NO_GRIPPER.urdf @ ea237cb, tabulated in design/G1_ARM.md), typed
  once here. Link masses of the arms are NOT the published ones: those (about 2.3 kg per arm) are CAD
  placeholders; each arm link below states the value chosen and why. Inertia tensors of re-massed links are
  the published tensors scaled by (new mass / published mass): this keeps the CAD's mass distribution
  (principal axes, radii of gyration) and keeps the tensor physically valid (triangle inequalities).
  CoMs are the published ones.

  Fixed torso pose (the controller's base frame is base_link, z up):
    waist lift  idx01_waist_lift_joint  = 0.30 m   (published prismatic, range 0..0.55 m)
    waist pitch idx02_waist_pitch_joint = 0.25 rad (published revolute, range 0..1.5708 rad; positive leans
                                                    the torso forward, 0.25 rad suits table-top work)
    head yaw / pitch                    = 0 rad
  They are fixed joints here: the origin of each is the published origin composed with the joint motion at
  that value (lift: z = 0.3485 + 0.30; pitch: rpy of Rx(-1.5708) * Rz(0.25)).

  Collision geometry: primitives ODE collides natively (box, cylinder, sphere), sized to enclose the G1's
  shells approximately; adjacent links overlap at the joints by design (the emulator filters parent/child
  pairs).

  Per arm, below link 7 (the flange, z out of the wrist):
    <arm>_ft_sensor_joint  (fixed) arm_<arm>_link7 -> <arm>_ft_sensor_link : the F/T sensor's measurement frame
    <arm>_tool_mount_joint (fixed) <arm>_ft_sensor_link -> <arm>_tool_mount_link : tool mount face
  Tools (gripper, peeler, eraser, knife) live in urdf/tools/<tool>.urdf and are composed onto
  <arm>_tool_mount_link at build time (urdf/compose.py).

  Visual geometry (what the emulator's cameras render, sim_ode/README.md "Cameras"): the collision primitives
  with the G1's colours (the materials below: white shells, grey actuator housings, black sensor and head).

  Cameras (the G1's three RGB cameras; intrinsics in urdf/cameras.toml): massless links on fixed joints, each a
  body frame <name>_camera_link (x along the optical axis, y left, z up) and its optical frame
  <name>_camera_optical_frame (z along the optical axis, x right in the image, y down: the pinhole model's axes).
    head_camera          on the head's face, 5 mm in front of its shell, looking 67 deg down at the table
                         workspace of both arms (its optical axis through (0.70, 0, 0.40) m of base_link, image
                         right = the robot's right; 110 deg wide: urdf/cameras.toml)
    <arm>_wrist_camera   on a bracket of link 7 beside the tool, 7 cm off the flange axis (along the tool mount's
                         y, clear of the gripper's 7 cm housing) and 10 cm out of the flange, tilted 19.3 deg towards
                         the axis so that it crosses 0.30 m out of the flange (beyond every tool's TCP): it sees the
                         tool's end and what lies in front of it, the tool at the bottom of the image
-->
<robot name="g1_dual_arm">
  <material name="g1_white"><color rgba="0.88 0.88 0.86 1"/></material>
  <material name="g1_grey"><color rgba="0.36 0.37 0.40 1"/></material>
  <material name="g1_black"><color rgba="0.10 0.10 0.11 1"/></material>
  <material name="aluminium"><color rgba="0.70 0.72 0.75 1"/></material>
  <material name="camera_black"><color rgba="0.05 0.05 0.05 1"/></material>
  <!-- ===================== torso (fixed) ===================== -->
  <!-- Published inertials: torso and head masses are plausible for the G1 (chassis and column), kept. -->
  <link name="base_link">
    <inertial>
      <origin xyz="-0.0134486971267798 0.00152103941353612 -0.0320076754329413" rpy="0 0 0"/>
      <mass value="23.209"/>
      <inertia ixx="0.387" ixy="0.000135" ixz="0.00669" iyy="0.3668" iyz="0.000106" izz="0.5469"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.5 0.45 0.25"/></geometry>
      <material name="g1_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.5 0.45 0.25"/></geometry>
    </collision>
  </link>
  <link name="waist_lift_link">
    <inertial>
      <origin xyz="0.0338351537064605 -0.00248044044451858 0.000838431095422365" rpy="0 0 0"/>
      <mass value="3.2628"/>
      <inertia ixx="0.01283" ixy="8.25e-06" ixz="1.38e-05" iyy="0.006104" iyz="-7.99e-06" izz="0.01117"/>
    </inertial>
    <visual>
      <origin xyz="0.02 0.0 -0.15" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.16 0.2 0.3"/></geometry>
      <material name="g1_white"/>
    </visual>
    <collision>
      <origin xyz="0.02 0.0 -0.15" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.16 0.2 0.3"/></geometry>
    </collision>
  </link>
  <link name="waist_pitch_link">
    <inertial>
      <origin xyz="0.193733558855111 -0.000484180179482319 -0.00124011422952511" rpy="0 0 0"/>
      <mass value="7.532"/>
      <inertia ixx="0.01655" ixy="0.000274" ixz="0.00103" iyy="0.04454" iyz="-0.000237" izz="0.0402"/>
    </inertial>
    <!-- upper torso: x forward, y down, z left in this frame -->
    <visual>
      <origin xyz="0.0 -0.16 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.16 0.28 0.26"/></geometry>
      <material name="g1_white"/>
    </visual>
    <collision>
      <origin xyz="0.0 -0.16 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.16 0.28 0.26"/></geometry>
    </collision>
  </link>
  <link name="head_yaw_link">
    <inertial>
      <origin xyz="0.0446068140025754 0.00241753143645124 0.0528373754603559" rpy="0 0 0"/>
      <mass value="0.41434"/>
      <inertia ixx="0.0001587" ixy="-1.05e-06" ixz="-6.59e-06" iyy="0.0001177" iyz="-2.65e-06" izz="0.0001709"/>
    </inertial>
  </link>
  <link name="head_pitch_link">
    <inertial>
      <origin xyz="0.0257009265816389 0.0316254080188787 -3.77390122592164e-05" rpy="0 0 0"/>
      <mass value="0.70706"/>
      <inertia ixx="0.002054" ixy="0.000348" ixz="-2.14e-06" iyy="0.002004" iyz="5.16e-08" izz="0.00185"/>
    </inertial>
    <visual>
      <origin xyz="0.03 0.03 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.09"/></geometry>
      <material name="g1_black"/>
    </visual>
    <collision>
      <origin xyz="0.03 0.03 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.09"/></geometry>
    </collision>
  </link>
  <!-- Head camera (urdf/cameras.toml "head"): on the face, 5 mm in front of the head shell's sphere. -->
  <link name="head_camera_link"/>
  <link name="head_camera_optical_frame"/>
  <joint name="head_camera_joint" type="fixed">
    <parent link="head_pitch_link"/>
    <child link="head_camera_link"/>
    <origin xyz="0.125 0.03 0.0" rpy="1.570798 -0.000002 0.917006"/>
  </joint>
  <joint name="head_camera_optical_joint" type="fixed">
    <parent link="head_camera_link"/>
    <child link="head_camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <!-- arm_base_link: the shoulder bar both arms hang from (published: no inertial, a pure frame). -->
  <link name="arm_base_link"/>

  <joint name="idx01_waist_lift_joint" type="fixed">
    <!-- published prismatic along z at origin z = 0.3485, fixed at lift = 0.30 m -->
    <parent link="base_link"/>
    <child link="waist_lift_link"/>
    <origin xyz="0.0 0.0 0.6485" rpy="0 0 0"/>
  </joint>
  <joint name="idx02_waist_pitch_joint" type="fixed">
    <!-- published revolute (origin 0.131 0 0, rpy -1.5708 0 0, axis z), fixed at pitch = 0.25 rad -->
    <parent link="waist_lift_link"/>
    <child link="waist_pitch_link"/>
    <origin xyz="0.131 0.0 0.0" rpy="-1.5708001178548736 0.2499999999982776 -9.379232480677402e-07"/>
  </joint>
  <joint name="idx03_head_yaw_joint" type="fixed">
    <!-- published revolute about z, fixed at 0 -->
    <parent link="waist_pitch_link"/>
    <child link="head_yaw_link"/>
    <origin xyz="0.0 -0.441 0.0" rpy="1.5708 0.0 0.0"/>
  </joint>
  <joint name="idx04_head_pitch_joint" type="fixed">
    <!-- published revolute about z, fixed at 0 -->
    <parent link="head_yaw_link"/>
    <child link="head_pitch_link"/>
    <origin xyz="0.050238 0.0 0.060065" rpy="-1.5708 0.0 0.0"/>
  </joint>
  <joint name="idx99_arm_base_joint" type="fixed">
    <parent link="waist_pitch_link"/>
    <child link="arm_base_link"/>
    <origin xyz="0.0 -0.305 0.0" rpy="1.5708 0.0 0.0"/>
  </joint>

  <!-- ===================== right arm ===================== -->
  <!-- moving mass of the arm (links 1..7): 6.10 kg; with sensor, mount and a tool 7-8 kg,
       in line with a 7-DoF arm whose shoulder joints are 60 Nm actuators. -->
  <link name="arm_right_base_link">
    <!-- 0.6 kg: shoulder mount + joint-1 actuator stator housing (published 0.376 kg, CAD placeholder); inertia = published x 1.596 -->
    <inertial>
      <origin xyz="0.00020641 -0.00057488 0.034396" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000388456" ixy="1.94707e-06" ixz="3.87818e-06" iyy="0.000383668" iyz="-1.0677e-05" izz="0.000513739"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.05" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="g1_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.05" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="arm_right_link1">
    <!-- 1.4 kg: carries the joint-2 actuator: a 60 Nm frameless motor + harmonic drive + encoder + driver is 1.0-1.3 kg, plus housing (published 0.49 kg); inertia = published x 2.836 -->
    <inertial>
      <origin xyz="0.0012679 -0.0001581 -0.018109" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.00213857" ixy="-6.83549e-06" ixz="-5.2188e-06" iyy="0.00187338" iyz="3.46029e-06" izz="0.000894854"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.02" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="g1_white"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.02" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="arm_right_link2">
    <!-- 1.3 kg: joint-3 actuator (60 Nm class, ~1.0 kg) + upper-arm shell (published 0.42-0.46 kg); inertia = published x 3.120 -->
    <inertial>
      <origin xyz="-0.00044207 -0.082298 0.00019486" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.0017034" ixy="1.47593e-05" ixz="7.76967e-06" iyy="0.00123285" iyz="-6.42792e-05" izz="0.00180325"/>
    </inertial>
    <visual>
      <origin xyz="0.0 -0.14 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.045" length="0.22"/></geometry>
      <material name="g1_white"/>
    </visual>
    <collision>
      <origin xyz="0.0 -0.14 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.045" length="0.22"/></geometry>
    </collision>
  </link>
  <link name="arm_right_link3">
    <!-- 1.1 kg: joint-4 elbow actuator (60 Nm class) + elbow housing (published 0.50 kg); inertia = published x 2.226 -->
    <inertial>
      <origin xyz="0.0010558 4.4416e-05 -0.056128" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.00298302" ixy="-1.5249e-06" ixz="-2.98302e-05" iyy="0.00316111" iyz="6.34448e-05" izz="0.000837249"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.05" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="g1_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.05" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="arm_right_link4">
    <!-- 0.9 kg: joint-5 actuator (30 Nm class, ~0.6 kg) + forearm shell over 0.2 m (published 0.27 kg); inertia = published x 3.276 -->
    <inertial>
      <origin xyz="2.4212e-05 -0.06248 0.002536" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.000959196" ixy="1.49383e-06" ixz="1.90005e-07" iyy="0.000617515" iyz="-3.66906e-06" izz="0.0010234"/>
    </inertial>
    <visual>
      <origin xyz="0.0 -0.09 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.04" length="0.14"/></geometry>
      <material name="g1_white"/>
    </visual>
    <collision>
      <origin xyz="0.0 -0.09 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.04" length="0.14"/></geometry>
    </collision>
  </link>
  <link name="arm_right_link5">
    <!-- 0.6 kg: joint-6 actuator (30 Nm class) in the wrist (published 0.25 kg); inertia = published x 2.387 -->
    <inertial>
      <origin xyz="2.6223e-06 -0.00023041 -0.024141" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000561359" ixy="-1.57285e-08" ixz="-4.63026e-08" iyy="0.000687617" iyz="-2.88794e-05" izz="0.000311946"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.025" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.038" length="0.07"/></geometry>
      <material name="g1_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.025" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.038" length="0.07"/></geometry>
    </collision>
  </link>
  <link name="arm_right_link6">
    <!-- 0.6 kg: joint-7 actuator (30 Nm class) + wrist shell (published 0.27 kg); inertia = published x 2.253 -->
    <inertial>
      <origin xyz="5.0382e-06 -0.086696 0.002556" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000708042" ixy="-2.72584e-09" ixz="2.25276e-07" iyy="0.000325749" iyz="-4.5731e-05" izz="0.000731021"/>
    </inertial>
    <visual>
      <origin xyz="0.0 -0.09 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.035" length="0.12"/></geometry>
      <material name="g1_white"/>
    </visual>
    <collision>
      <origin xyz="0.0 -0.09 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.035" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="arm_right_link7">
    <!-- 0.2 kg: output flange + bearing of joint 7 (published 0.06 kg); inertia = published x 3.248 -->
    <inertial>
      <origin xyz="-7.5134e-05 -0.00024521 -0.016705" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="5.97921e-05" ixy="1.13024e-07" ixz="-1.06853e-08" iyy="5.90451e-05" iyz="3.67002e-07" izz="9.27249e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.015" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.035" length="0.03"/></geometry>
      <material name="g1_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.015" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.035" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="arm_right_base_joint" type="fixed">
    <parent link="arm_base_link"/>
    <child link="arm_right_base_link"/>
    <origin xyz="0.0 -0.025 0.0" rpy="-1.5707926535897934 -2.653589793355844e-06 3.141592653589793"/>
  </joint>
  <joint name="idx12_right_arm_joint1" type="revolute">
    <parent link="arm_right_base_link"/>
    <child link="arm_right_link1"/>
    <origin xyz="0.0 0.0 0.188" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.14" upper="3.14" effort="60.0" velocity="3.14"/>
  </joint>
  <joint name="idx13_right_arm_joint2" type="revolute">
    <parent link="arm_right_link1"/>
    <child link="arm_right_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5708 0.0 -1.5708"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.09" upper="2.09" effort="60.0" velocity="3.14"/>
  </joint>
  <joint name="idx14_right_arm_joint3" type="revolute">
    <parent link="arm_right_link2"/>
    <child link="arm_right_link3"/>
    <origin xyz="0.0 -0.305 0.0" rpy="-1.5707926535897934 -1.5707926535897934 3.141592653589793"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.14" upper="3.14" effort="60.0" velocity="3.14"/>
  </joint>
  <joint name="idx15_right_arm_joint4" type="revolute">
    <parent link="arm_right_link3"/>
    <child link="arm_right_link4"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5708 0.0 3.1415853071795867"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.48" upper="1.48" effort="60.0" velocity="3.14"/>
  </joint>
  <joint name="idx16_right_arm_joint5" type="revolute">
    <parent link="arm_right_link4"/>
    <child link="arm_right_link5"/>
    <origin xyz="0.0 -0.1975 0.0" rpy="-1.5708 0.0 -3.1415853071795867"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.14" upper="3.14" effort="30.0" velocity="3.14"/>
  </joint>
  <joint name="idx17_right_arm_joint6" type="revolute">
    <parent link="arm_right_link5"/>
    <child link="arm_right_link6"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5708 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.74" upper="1.74" effort="30.0" velocity="3.14"/>
  </joint>
  <joint name="idx18_right_arm_joint7" type="revolute">
    <parent link="arm_right_link6"/>
    <child link="arm_right_link7"/>
    <origin xyz="0.0 -0.1805 0.0" rpy="1.5708 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.14" upper="3.14" effort="30.0" velocity="3.14"/>
  </joint>
  <!-- 6-axis F/T sensor: a cylinder r 0.0375 m x 0.035 m, 0.25 kg (the class of sensor a 30 Nm wrist carries).
       The link's frame is the sensor's measurement frame, on its tool-side face, axes parallel to the flange
       (z out of the wrist). Its body lies between the flange and that face, so its inertial sits at z = -h/2:
       the sensor does not measure its own body, only what is mounted beyond this frame. -->
  <link name="right_ft_sensor_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.0175" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.000113411" ixy="0" ixz="0" iyy="0.000113411" iyz="0" izz="0.000175781"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.0175" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.0375" length="0.035"/></geometry>
      <material name="g1_black"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.0175" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.0375" length="0.035"/></geometry>
    </collision>
  </link>
  <joint name="right_ft_sensor_joint" type="fixed">
    <parent link="arm_right_link7"/>
    <child link="right_ft_sensor_link"/>
    <origin xyz="0.0 0.0 0.035" rpy="0 0 0"/>
  </joint>
  <!-- Tool mount: an 8 mm aluminium adapter plate (0.06 kg) on the sensor face; the mount frame is its tool-side
       face, clocked about z like the G1's hand mount (published hand joint yaw 0.5236 rad). -->
  <link name="right_tool_mount_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.004" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="2.14138e-05" ixy="0" ixz="0" iyy="2.14138e-05" iyz="0" izz="4.21875e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.004" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.0375" length="0.008"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.004" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.0375" length="0.008"/></geometry>
    </collision>
  </link>
  <joint name="right_tool_mount_joint" type="fixed">
    <parent link="right_ft_sensor_link"/>
    <child link="right_tool_mount_link"/>
    <origin xyz="0.0 0.0 0.008" rpy="0.0 0.0 0.5236"/>
  </joint>
  <!-- Wrist camera (urdf/cameras.toml "wrist_right"): a 40 x 24 x 20 mm housing behind the lens on link 7. -->
  <link name="right_wrist_camera_link">
    <visual>
      <origin xyz="-0.012 0 0" rpy="0 0 0"/>
      <geometry><box size="0.024 0.04 0.02"/></geometry>
      <material name="camera_black"/>
    </visual>
  </link>
  <link name="right_wrist_camera_optical_frame"/>
  <joint name="right_wrist_camera_joint" type="fixed">
    <parent link="arm_right_link7"/>
    <child link="right_wrist_camera_link"/>
    <origin xyz="-0.035000 0.060622 0.100000" rpy="0.000000 -1.234122 -1.047196"/>
  </joint>
  <joint name="right_wrist_camera_optical_joint" type="fixed">
    <parent link="right_wrist_camera_link"/>
    <child link="right_wrist_camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>

  <!-- ===================== left arm ===================== -->
  <!-- moving mass of the arm (links 1..7): 6.10 kg; with sensor, mount and a tool 7-8 kg,
       in line with a 7-DoF arm whose shoulder joints are 60 Nm actuators. -->
  <link name="arm_left_base_link">
    <!-- 0.6 kg: shoulder mount + joint-1 actuator stator housing (published 0.376 kg, CAD placeholder); inertia = published x 1.596 -->
    <inertial>
      <origin xyz="-0.00020641 0.00057488 0.032296" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000388456" ixy="1.94707e-06" ixz="-3.87818e-06" iyy="0.000383668" iyz="1.0677e-05" izz="0.000513739"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.05" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="g1_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.05" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="arm_left_link1">
    <!-- 1.4 kg: carries the joint-2 actuator: a 60 Nm frameless motor + harmonic drive + encoder + driver is 1.0-1.3 kg, plus housing (published 0.49 kg); inertia = published x 2.836 -->
    <inertial>
      <origin xyz="-0.0012655 -0.00043778 -0.018388" rpy="0 0 0"/>
      <mass value="1.4"/>
      <inertia ixx="0.00213857" ixy="1.89749e-05" ixz="1.73298e-05" iyy="0.00186515" iyz="3.46029e-06" izz="0.000903363"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.02" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="g1_white"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.02" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="arm_left_link2">
    <!-- 1.3 kg: joint-3 actuator (60 Nm class, ~1.0 kg) + upper-arm shell (published 0.42-0.46 kg); inertia = published x 2.811 -->
    <inertial>
      <origin xyz="5.3037e-05 -0.078258 0.0047084" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.00184746" ixy="1.04292e-06" ixz="-1.03168e-05" iyy="0.00122171" iyz="-7.08401e-05" izz="0.00204003"/>
    </inertial>
    <visual>
      <origin xyz="0.0 -0.14 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.045" length="0.22"/></geometry>
      <material name="g1_white"/>
    </visual>
    <collision>
      <origin xyz="0.0 -0.14 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.045" length="0.22"/></geometry>
    </collision>
  </link>
  <link name="arm_left_link3">
    <!-- 1.1 kg: joint-4 elbow actuator (60 Nm class) + elbow housing (published 0.50 kg); inertia = published x 2.199 -->
    <inertial>
      <origin xyz="-0.0012032 0.0008714 -0.055265" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.00286291" ixy="6.90441e-06" ixz="3.14436e-05" iyy="0.00313777" iyz="5.36521e-05" izz="0.000738596"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.05" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="g1_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.05" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="arm_left_link4">
    <!-- 0.9 kg: joint-5 actuator (30 Nm class, ~0.6 kg) + forearm shell over 0.2 m (published 0.27 kg); inertia = published x 3.276 -->
    <inertial>
      <origin xyz="3.7035e-05 -0.06248 0.0025377" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.000959196" ixy="1.52659e-06" ixz="2.04419e-07" iyy="0.000617515" iyz="-3.6363e-06" izz="0.0010234"/>
    </inertial>
    <visual>
      <origin xyz="0.0 -0.09 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.04" length="0.14"/></geometry>
      <material name="g1_white"/>
    </visual>
    <collision>
      <origin xyz="0.0 -0.09 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.04" length="0.14"/></geometry>
    </collision>
  </link>
  <link name="arm_left_link5">
    <!-- 0.6 kg: joint-6 actuator (30 Nm class) in the wrist (published 0.25 kg); inertia = published x 2.387 -->
    <inertial>
      <origin xyz="-7.9404e-07 -0.00023094 -0.024143" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000561359" ixy="-3.22209e-09" ixz="-4.84506e-08" iyy="0.000687617" iyz="-2.88794e-05" izz="0.000311946"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.025" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.038" length="0.07"/></geometry>
      <material name="g1_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.025" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.038" length="0.07"/></geometry>
    </collision>
  </link>
  <link name="arm_left_link6">
    <!-- 0.6 kg: joint-7 actuator (30 Nm class) + wrist shell (published 0.27 kg); inertia = published x 2.253 -->
    <inertial>
      <origin xyz="1.769e-06 -0.086692 0.0025571" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000708042" ixy="-6.60059e-09" ixz="2.25276e-07" iyy="0.000325749" iyz="-4.5731e-05" izz="0.000731021"/>
    </inertial>
    <visual>
      <origin xyz="0.0 -0.09 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.035" length="0.12"/></geometry>
      <material name="g1_white"/>
    </visual>
    <collision>
      <origin xyz="0.0 -0.09 0.0" rpy="1.5707963267948966 0.0 0.0"/>
      <geometry><cylinder radius="0.035" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="arm_left_link7">
    <!-- 0.2 kg: output flange + bearing of joint 7 (published 0.06 kg); inertia = published x 3.248 -->
    <inertial>
      <origin xyz="-7.5113e-05 -0.00024521 -0.016705" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="5.97921e-05" ixy="1.13024e-07" ixz="-1.05229e-08" iyy="5.90451e-05" iyz="3.67002e-07" izz="9.27249e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.015" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.035" length="0.03"/></geometry>
      <material name="g1_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.015" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.035" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="arm_left_base_joint" type="fixed">
    <parent link="arm_base_link"/>
    <child link="arm_left_base_link"/>
    <origin xyz="0.0 0.025 0.0" rpy="-1.5708 0.0 0.0"/>
  </joint>
  <joint name="idx05_left_arm_joint1" type="revolute">
    <parent link="arm_left_base_link"/>
    <child link="arm_left_link1"/>
    <origin xyz="0.0 0.0 0.1859" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.14" upper="3.14" effort="60.0" velocity="3.14"/>
  </joint>
  <joint name="idx06_left_arm_joint2" type="revolute">
    <parent link="arm_left_link1"/>
    <child link="arm_left_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5708 0.0 1.5708"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.09" upper="2.09" effort="60.0" velocity="3.14"/>
  </joint>
  <joint name="idx07_left_arm_joint3" type="revolute">
    <parent link="arm_left_link2"/>
    <child link="arm_left_link3"/>
    <origin xyz="0.0 -0.305 0.0" rpy="-1.5707926535897934 1.5707926535897934 3.141592653589793"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.14" upper="3.14" effort="60.0" velocity="3.14"/>
  </joint>
  <joint name="idx08_left_arm_joint4" type="revolute">
    <parent link="arm_left_link3"/>
    <child link="arm_left_link4"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5708 0.0 3.1415853071795867"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.48" upper="1.48" effort="60.0" velocity="3.14"/>
  </joint>
  <joint name="idx09_left_arm_joint5" type="revolute">
    <parent link="arm_left_link4"/>
    <child link="arm_left_link5"/>
    <origin xyz="0.0 -0.1975 0.0" rpy="-1.5708 0.0 -3.1415853071795867"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.14" upper="3.14" effort="30.0" velocity="3.14"/>
  </joint>
  <joint name="idx10_left_arm_joint6" type="revolute">
    <parent link="arm_left_link5"/>
    <child link="arm_left_link6"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5708 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-1.74" upper="1.74" effort="30.0" velocity="3.14"/>
  </joint>
  <joint name="idx11_left_arm_joint7" type="revolute">
    <parent link="arm_left_link6"/>
    <child link="arm_left_link7"/>
    <origin xyz="0.0 -0.1805 0.0" rpy="1.5708 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.14" upper="3.14" effort="30.0" velocity="3.14"/>
  </joint>
  <!-- 6-axis F/T sensor: a cylinder r 0.0375 m x 0.035 m, 0.25 kg (the class of sensor a 30 Nm wrist carries).
       The link's frame is the sensor's measurement frame, on its tool-side face, axes parallel to the flange
       (z out of the wrist). Its body lies between the flange and that face, so its inertial sits at z = -h/2:
       the sensor does not measure its own body, only what is mounted beyond this frame. -->
  <link name="left_ft_sensor_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.0175" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.000113411" ixy="0" ixz="0" iyy="0.000113411" iyz="0" izz="0.000175781"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.0175" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.0375" length="0.035"/></geometry>
      <material name="g1_black"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.0175" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.0375" length="0.035"/></geometry>
    </collision>
  </link>
  <joint name="left_ft_sensor_joint" type="fixed">
    <parent link="arm_left_link7"/>
    <child link="left_ft_sensor_link"/>
    <origin xyz="0.0 0.0 0.035" rpy="0 0 0"/>
  </joint>
  <!-- Tool mount: an 8 mm aluminium adapter plate (0.06 kg) on the sensor face; the mount frame is its tool-side
       face, clocked about z like the G1's hand mount (published hand joint yaw -0.5236 rad). -->
  <link name="left_tool_mount_link">
    <inertial>
      <origin xyz="0.0 0.0 -0.004" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="2.14138e-05" ixy="0" ixz="0" iyy="2.14138e-05" iyz="0" izz="4.21875e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 -0.004" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.0375" length="0.008"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 -0.004" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.0375" length="0.008"/></geometry>
    </collision>
  </link>
  <joint name="left_tool_mount_joint" type="fixed">
    <parent link="left_ft_sensor_link"/>
    <child link="left_tool_mount_link"/>
    <origin xyz="0.0 0.0 0.008" rpy="0.0 0.0 -0.5236"/>
  </joint>
  <!-- Wrist camera (urdf/cameras.toml "wrist_left"): a 40 x 24 x 20 mm housing behind the lens on link 7. -->
  <link name="left_wrist_camera_link">
    <visual>
      <origin xyz="-0.012 0 0" rpy="0 0 0"/>
      <geometry><box size="0.024 0.04 0.02"/></geometry>
      <material name="camera_black"/>
    </visual>
  </link>
  <link name="left_wrist_camera_optical_frame"/>
  <joint name="left_wrist_camera_joint" type="fixed">
    <parent link="arm_left_link7"/>
    <child link="left_wrist_camera_link"/>
    <origin xyz="0.035000 0.060622 0.100000" rpy="0.000000 -1.234122 -2.094396"/>
  </joint>
  <joint name="left_wrist_camera_optical_joint" type="fixed">
    <parent link="left_wrist_camera_link"/>
    <child link="left_wrist_camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
</robot>
