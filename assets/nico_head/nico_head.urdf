<?xml version="1.0"?>
<!--
  NICO head: the same kinematic chain as nico_head.xml (MJCF), for ROS-side tools and yourdfpy.
  Frames: x forward, y to the robot's left, z up; metres and radians. The camera links use
  MuJoCo's (and OpenGL's) camera convention: the camera looks along its -z axis, +y is image
  up, +x image right. tests/test_urdf.py checks that both models agree on every frame below.
-->
<robot name="nico_head">
  <material name="shell"><color rgba="0.86 0.86 0.84 1"/></material>
  <material name="joint_cover"><color rgba="0.25 0.25 0.27 1"/></material>
  <material name="led"><color rgba="0.93 0.92 0.92 1"/></material>

  <link name="neck_base">
    <visual>
      <origin xyz="0 0 0.04"/>
      <geometry><cylinder radius="0.018" length="0.08"/></geometry>
      <material name="joint_cover"/>
    </visual>
  </link>

  <joint name="head_pan" type="revolute">
    <parent link="neck_base"/>
    <child link="neck"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.12414" upper="3.14159" effort="2" velocity="3"/>
  </joint>

  <link name="neck">
    <inertial>
      <origin xyz="0 0 0.005"/>
      <mass value="0.08"/>
      <inertia ixx="2e-5" iyy="2e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <!-- Positive tilt pitches the face down (right-hand rule about +y). -->
  <joint name="head_tilt" type="revolute">
    <parent link="neck"/>
    <child link="head"/>
    <origin xyz="0 0 0.02" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.55334" upper="1.37881" effort="2" velocity="3"/>
  </joint>

  <link name="head">
    <inertial>
      <origin xyz="0 0 0.085"/>
      <mass value="0.45"/>
      <inertia ixx="1.6e-3" iyy="1.5e-3" izz="1.2e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="-0.012 0 0.085"/>
      <geometry><sphere radius="0.085"/></geometry>
      <material name="shell"/>
    </visual>
    <collision>
      <origin xyz="-0.008 0 0.085"/>
      <geometry><sphere radius="0.09"/></geometry>
    </collision>
  </link>

  <joint name="left_eye_joint" type="fixed">
    <parent link="head"/>
    <child link="left_eye"/>
    <origin xyz="0.0765 0.032 0.097" rpy="1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <link name="left_eye"/>

  <joint name="right_eye_joint" type="fixed">
    <parent link="head"/>
    <child link="right_eye"/>
    <origin xyz="0.0765 -0.032 0.097" rpy="1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <link name="right_eye"/>

  <!-- LED panels: centre of the panel's front face; the panel spans the local y-z plane. -->
  <joint name="left_brow_panel_joint" type="fixed">
    <parent link="head"/>
    <child link="left_brow_panel"/>
    <origin xyz="0.0725 0.030 0.125" rpy="0 0 0"/>
  </joint>
  <link name="left_brow_panel">
    <visual><geometry><box size="0.001 0.028 0.028"/></geometry><material name="led"/></visual>
  </link>

  <joint name="right_brow_panel_joint" type="fixed">
    <parent link="head"/>
    <child link="right_brow_panel"/>
    <origin xyz="0.0725 -0.030 0.125" rpy="0 0 0"/>
  </joint>
  <link name="right_brow_panel">
    <visual><geometry><box size="0.001 0.028 0.028"/></geometry><material name="led"/></visual>
  </link>

  <joint name="mouth_panel_joint" type="fixed">
    <parent link="head"/>
    <child link="mouth_panel"/>
    <origin xyz="0.0725 0 0.036" rpy="0 0 0"/>
  </joint>
  <link name="mouth_panel">
    <visual><geometry><box size="0.001 0.056 0.028"/></geometry><material name="led"/></visual>
  </link>
</robot>
