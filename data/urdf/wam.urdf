<?xml version="1.0"?>
<!--
  Barrett WAM, 7 DOF, written for learch-torch from the standard Denavit-Hartenberg table
  (T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)):

    joint   a (m)    alpha    d (m)   limits (rad)
      1     0        -pi/2    0       +-2.6
      2     0         pi/2    0       +-2.0
      3     0.045    -pi/2    0.55    +-2.8
      4    -0.045     pi/2    0       [-0.9, 3.1]
      5     0        -pi/2    0.3     [-4.76, 1.24]
      6     0         pi/2    0       +-1.6
      7     0         0       0.06    +-3.0

  Link frame wam/linkI is the DH frame I-1 turned by theta_I about its z axis, so joint I+1 carries the
  constant part Tz(d_I) Tx(a_I) Rx(alpha_I) as its origin and turns about z. The shoulder centre (DH frame 0)
  sits 0.346 m above the base mounting plate (the frame of wam/base). At q = 0 the arm points straight up.
  Link geometry is plausible, not a CAD model: cylinders and spheres of roughly the real sizes. Masses and
  inertias are rough and only there to make the file complete.
-->
<robot name="wam">
  <material name="grey"><color rgba="0.6 0.6 0.62 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.22 1"/></material>

  <link name="wam/base">
    <visual>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <geometry><box size="0.26 0.26 0.26"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <geometry><box size="0.26 0.26 0.26"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.13" rpy="0 0 0"/>
      <mass value="9.97"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>

  <link name="wam/link1">
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.16"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.16"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="8.39"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>
    </inertial>
  </link>

  <link name="wam/link2">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.85"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/>
    </inertial>
  </link>

  <!-- upper arm: from the shoulder centre 0.55 m along z to the elbow -->
  <link name="wam/link3">
    <visual>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.55"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.55"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.3" rpy="0 0 0"/>
      <mass value="1.73"/>
      <inertia ixx="0.06" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <!-- elbow housing -->
  <link name="wam/link4">
    <visual>
      <origin xyz="-0.045 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="-0.045 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.17"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>

  <!-- forearm: 0.3 m along z to the wrist centre -->
  <link name="wam/link5">
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.3"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.3"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.0005"/>
    </inertial>
  </link>

  <!-- wrist -->
  <link name="wam/link6">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.22"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.003"/>
    </inertial>
  </link>

  <link name="wam/link7">
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>

  <!-- Barrett hand: palm and closed fingers as one block, 0.18 m long -->
  <link name="wam/hand">
    <visual>
      <origin xyz="0 0 0.09" rpy="0 0 0"/>
      <geometry><box size="0.1 0.08 0.18"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.09" rpy="0 0 0"/>
      <geometry><box size="0.1 0.08 0.18"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <joint name="wam/j1" type="revolute">
    <parent link="wam/base"/>
    <child link="wam/link1"/>
    <origin xyz="0 0 0.346" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="60" velocity="2.0"/>
  </joint>

  <joint name="wam/j2" type="revolute">
    <parent link="wam/link1"/>
    <child link="wam/link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" effort="60" velocity="2.0"/>
  </joint>

  <joint name="wam/j3" type="revolute">
    <parent link="wam/link2"/>
    <child link="wam/link3"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" effort="45" velocity="2.0"/>
  </joint>

  <joint name="wam/j4" type="revolute">
    <parent link="wam/link3"/>
    <child link="wam/link4"/>
    <origin xyz="0.045 0 0.55" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9" upper="3.1" effort="30" velocity="2.0"/>
  </joint>

  <joint name="wam/j5" type="revolute">
    <parent link="wam/link4"/>
    <child link="wam/link5"/>
    <origin xyz="-0.045 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.76" upper="1.24" effort="10" velocity="2.0"/>
  </joint>

  <joint name="wam/j6" type="revolute">
    <parent link="wam/link5"/>
    <child link="wam/link6"/>
    <origin xyz="0 0 0.3" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6" upper="1.6" effort="10" velocity="2.0"/>
  </joint>

  <joint name="wam/j7" type="revolute">
    <parent link="wam/link6"/>
    <child link="wam/link7"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="5" velocity="2.0"/>
  </joint>

  <joint name="wam/tool" type="fixed">
    <parent link="wam/link7"/>
    <child link="wam/hand"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
  </joint>
</robot>
