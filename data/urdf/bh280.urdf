<?xml version="1.0"?>
<!--
  Barrett BH8-280 hand, written for learch-torch from its published dimensions. Sources (see
  /work/shared/design/FACTS.md, "Wave 2 facts"):
    R = RobotnikAutomation/barrett_hand_common barrett_hand_description/urdf/bh280.urdf.xacro
    G = graspit-simulator/graspit models/robots/BarrettBH8_280/BarrettBH8_280.xml
    O = rdiankov/openrave src/robots/barretthand.kinbody.xml
    "measured" = computed from the meshes of R and G for FACTS.md.

  Frame bh/base is R's base frame: origin at the wrist mount, z out of the palm (the approach direction), fingers
  F1 (x > 0) and F2 (x < 0) on the +y side, F3 on the -y side. Every link frame of a finger has its x axis along
  the link (towards the tip) and closes by a positive turn about its -y axis, which moves the finger from lying
  flat and radially outward (proximal angle 0) up and in over the palm.

  Numbers:
    spread axes of F1/F2 at (+-0.025, 0, 0.0415), both 0..pi, opposite senses ............ R, G, O
    knuckle to proximal axis 0.050 radial and +0.0339 in z (so z = 0.0754) ................ R, G, O (radial), R (z)
    F3 proximal axis at (0, -0.050, 0.0754), no spread ....................................... R
    proximal link 0.070 from proximal to distal axis, 0..2.44 rad ........................... G, O (R: 0.06994)
    distal joint 0..0.84 rad, coupled distal = proximal / 3 (the mimic below) ................ R (range), G, O (1/3)
    fixed bends at q = 0: proximal -2.46 deg (drooping), distal +42.46 deg (curled in) ....... G
    distal axis to fingertip 0.059 ............................................................ measured (R, G)
    palm surface (frame bh/palm) 0.0033 above the proximal axes, z = 0.0787 .................. G (chains at z
        -3.32 / -3.05 mm below its palm frame, whose approach reference is the palm origin) with R's 0.0754
    palm 89 x 109.5 mm (box below, 0.0787 deep to the mount) .................................. measured
  Left out: R's 0.003 m sideways offset of the distal axis and G's sub-millimetre axial offsets (d = -0.8 / 0.2
  mm); the finger links are boxes of a plausible size (about 25 mm wide), not the CAD meshes. pytorch-kinematics
  parses but does not apply <mimic>: learch_torch.tasks.grasp.hand reads the multipliers from this file and
  expands the four actuated values (spread, three proximal angles) into the eight joint values itself.
  Masses and inertias are rough and only there to make the file complete.
-->
<robot name="bh280">
  <material name="grey"><color rgba="0.65 0.65 0.68 1"/></material>
  <material name="dark"><color rgba="0.25 0.25 0.28 1"/></material>

  <link name="bh/base">
    <visual><origin xyz="0 0 0.03935"/><geometry><box size="0.089 0.1095 0.0787"/></geometry><material name="grey"/></visual>
    <inertial><mass value="0.8"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <link name="bh/palm"/>
  <joint name="bh/palm_joint" type="fixed">
    <parent link="bh/base"/><child link="bh/palm"/><origin xyz="0 0 0.0787" rpy="0 0 0"/>
  </joint>

  <!-- ======================= finger 1 (x > 0): spread about -z ======================= -->
  <link name="bh/f1_knuckle">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="bh/j11" type="revolute">
    <parent link="bh/base"/><child link="bh/f1_knuckle"/>
    <origin xyz="0.025 0 0.0415" rpy="0 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="0" upper="3.14159265" effort="5" velocity="1"/>
  </joint>
  <link name="bh/f1_proximal">
    <visual><origin xyz="0.035 0 0"/><geometry><box size="0.07 0.025 0.02"/></geometry><material name="dark"/></visual>
    <inertial><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <!-- origin: 0.050 radial (+y at spread 0) and +0.0339 up; yaw pi/2 puts x radially outward; pitch +2.46 deg droops it -->
  <joint name="bh/j12" type="revolute">
    <parent link="bh/f1_knuckle"/><child link="bh/f1_proximal"/>
    <origin xyz="0 0.05 0.0339" rpy="0 0.042935 1.5707963"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.44" effort="5" velocity="1"/>
  </joint>
  <link name="bh/f1_distal">
    <visual><origin xyz="0.0295 0 0"/><geometry><box size="0.059 0.022 0.018"/></geometry><material name="dark"/></visual>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="bh/j13" type="revolute">
    <parent link="bh/f1_proximal"/><child link="bh/f1_distal"/>
    <origin xyz="0.070 0 0" rpy="0 -0.741069 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.84" effort="5" velocity="1"/>
    <mimic joint="bh/j12" multiplier="0.333333333333" offset="0"/>
  </joint>
  <link name="bh/f1_tip"/>
  <joint name="bh/f1_tip_joint" type="fixed">
    <parent link="bh/f1_distal"/><child link="bh/f1_tip"/><origin xyz="0.059 0 0" rpy="0 0 0"/>
  </joint>

  <!-- ======================= finger 2 (x < 0): spread about +z, mimics j11 ======================= -->
  <link name="bh/f2_knuckle">
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="bh/j21" type="revolute">
    <parent link="bh/base"/><child link="bh/f2_knuckle"/>
    <origin xyz="-0.025 0 0.0415" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="3.14159265" effort="5" velocity="1"/>
    <mimic joint="bh/j11" multiplier="1" offset="0"/>
  </joint>
  <link name="bh/f2_proximal">
    <visual><origin xyz="0.035 0 0"/><geometry><box size="0.07 0.025 0.02"/></geometry><material name="dark"/></visual>
    <inertial><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="bh/j22" type="revolute">
    <parent link="bh/f2_knuckle"/><child link="bh/f2_proximal"/>
    <origin xyz="0 0.05 0.0339" rpy="0 0.042935 1.5707963"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.44" effort="5" velocity="1"/>
  </joint>
  <link name="bh/f2_distal">
    <visual><origin xyz="0.0295 0 0"/><geometry><box size="0.059 0.022 0.018"/></geometry><material name="dark"/></visual>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="bh/j23" type="revolute">
    <parent link="bh/f2_proximal"/><child link="bh/f2_distal"/>
    <origin xyz="0.070 0 0" rpy="0 -0.741069 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.84" effort="5" velocity="1"/>
    <mimic joint="bh/j22" multiplier="0.333333333333" offset="0"/>
  </joint>
  <link name="bh/f2_tip"/>
  <joint name="bh/f2_tip_joint" type="fixed">
    <parent link="bh/f2_distal"/><child link="bh/f2_tip"/><origin xyz="0.059 0 0" rpy="0 0 0"/>
  </joint>

  <!-- ======================= finger 3 (-y side, no spread) ======================= -->
  <link name="bh/f3_proximal">
    <visual><origin xyz="0.035 0 0"/><geometry><box size="0.07 0.025 0.02"/></geometry><material name="dark"/></visual>
    <inertial><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <!-- yaw -pi/2 puts x radially outward (-y) -->
  <joint name="bh/j32" type="revolute">
    <parent link="bh/base"/><child link="bh/f3_proximal"/>
    <origin xyz="0 -0.05 0.0754" rpy="0 0.042935 -1.5707963"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.44" effort="5" velocity="1"/>
  </joint>
  <link name="bh/f3_distal">
    <visual><origin xyz="0.0295 0 0"/><geometry><box size="0.059 0.022 0.018"/></geometry><material name="dark"/></visual>
    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="bh/j33" type="revolute">
    <parent link="bh/f3_proximal"/><child link="bh/f3_distal"/>
    <origin xyz="0.070 0 0" rpy="0 -0.741069 0"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.84" effort="5" velocity="1"/>
    <mimic joint="bh/j32" multiplier="0.333333333333" offset="0"/>
  </joint>
  <link name="bh/f3_tip"/>
  <joint name="bh/f3_tip_joint" type="fixed">
    <parent link="bh/f3_distal"/><child link="bh/f3_tip"/><origin xyz="0.059 0 0" rpy="0 0 0"/>
  </joint>
</robot>
