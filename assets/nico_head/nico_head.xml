<!--
  NICO (Neuro-Inspired COmpanion) head: yaw and pitch neck, two eye cameras and the LED face.
  Frame convention (as in ROS and MuJoCo Menagerie): x forward (out of the face), y to the
  robot's left, z up. Lengths in metres, angles in radians. Dimensions and sources: README.md.
-->
<mujoco model="nico_head">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="nico_head">
      <joint damping="0.4" armature="0.005" frictionloss="0.01"/>
      <position kp="8" kv="0.3" forcerange="-2 2"/>
      <default class="visual">
        <geom type="mesh" contype="0" conaffinity="0" group="2" density="0"/>
        <default class="shell">
          <geom material="shell"/>
        </default>
        <default class="led_panel">
          <geom type="mesh" material="face_leds"/>
        </default>
      </default>
      <default class="collision">
        <geom group="3" contype="1" conaffinity="1" density="0" rgba="0.5 0.6 0.7 0.3"/>
      </default>
      <default class="eye_camera">
        <!-- NICO's eye cameras are 2 MP units: the image --sensing eyes renders by default. -->
        <camera fovy="60" mode="fixed" resolution="1920 1080"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="shell" rgba="0.86 0.86 0.84 1" specular="0.1" shininess="0.2"/>
    <!-- The face mask is back-lit: its emission saturates the colour to white, the colour of
         the LED atlas' background, so the panels blend into the mask exactly. (Untextured:
         a texture on this large surface would double its cost on a software rasteriser.) -->
    <material name="face" rgba="1 1 1 1" emission="1" specular="0" shininess="0"/>
    <material name="joint_cover" rgba="0.25 0.25 0.27 1" specular="0.2" shininess="0.3"/>
    <material name="lens" rgba="0.03 0.03 0.04 1" specular="0.6" shininess="0.8"/>
    <!-- LED panels share one texture atlas, written at run time from the LED matrices
         (nicosim.leds, 8 texels per LED): brows side by side in the top half, the mouth in
         the bottom half. The flat colour is what a bare viewer shows. -->
    <texture name="face_leds" type="2d" builtin="flat" width="128" height="128" rgb1="1 1 1"/>
    <material name="face_leds" texture="face_leds" emission="1" specular="0" shininess="0"/>
    <!-- Flat quads facing +x (vertices: bottom-left, bottom-right, top-right, top-left as the
         viewer sees them); texcoords pick each panel's part of the atlas, texture row 0 at
         the top. Brows: 8 x 8 LEDs at a 3.5 mm pitch, mouth: 16 x 8. -->
    <mesh name="left_brow_panel" inertia="shell"
          vertex="0 -0.014 -0.014  0 0.014 -0.014  0 0.014 0.014  0 -0.014 0.014"
          texcoord="0 0.5  0.5 0.5  0.5 0  0 0" face="0 1 2  0 2 3"/>
    <mesh name="right_brow_panel" inertia="shell"
          vertex="0 -0.014 -0.014  0 0.014 -0.014  0 0.014 0.014  0 -0.014 0.014"
          texcoord="0.5 0.5  1 0.5  1 0  0.5 0" face="0 1 2  0 2 3"/>
    <mesh name="mouth_panel" inertia="shell"
          vertex="0 -0.028 -0.014  0 0.028 -0.014  0 0.028 0.014  0 -0.028 0.014"
          texcoord="0 1  1 1  1 0.5  0 0.5" face="0 1 2  0 2 3"/>
  </asset>

  <worldbody>
    <body name="neck_base" childclass="nico_head">
      <geom name="shoulder_mount" class="visual" type="cylinder" size="0.045 0.01" pos="0 0 0.01" material="joint_cover"/>
      <geom name="neck_column" class="visual" type="cylinder" size="0.018 0.03" pos="0 0 0.05" material="joint_cover"/>
      <body name="neck" pos="0 0 0.08">
        <inertial pos="0 0 0.005" mass="0.08" diaginertia="2e-5 2e-5 1e-5"/>
        <joint name="head_pan" axis="0 0 1" range="-3.12414 3.14159"/>
        <geom name="neck_yoke" class="visual" type="box" size="0.016 0.022 0.006" pos="0 0 0.004" material="joint_cover"/>
        <geom name="neck_collision" class="collision" type="cylinder" size="0.02 0.01" pos="0 0 0.005"/>
        <body name="head" pos="0 0 0.02">
          <inertial pos="0 0 0.085" mass="0.45" diaginertia="1.6e-3 1.5e-3 1.2e-3"/>
          <!-- Positive tilt pitches the face down (right-hand rule about +y). -->
          <joint name="head_tilt" axis="0 1 0" range="-1.55334 1.37881"/>
          <geom name="tilt_hub" class="visual" type="cylinder" size="0.012 0.035" zaxis="0 1 0" material="joint_cover"/>
          <geom name="skull" class="shell" type="ellipsoid" size="0.08 0.075 0.095" pos="-0.012 0 0.085"/>
          <geom name="face_plate" class="visual" type="cylinder" size="0.072 0.006" pos="0.066 0 0.085" zaxis="1 0 0" material="face"/>
          <geom name="head_collision" class="collision" type="ellipsoid" size="0.086 0.077 0.097" pos="-0.008 0 0.085"/>
          <geom name="left_eye_lens" class="visual" type="sphere" size="0.010" pos="0.066 0.032 0.097" material="lens"/>
          <geom name="right_eye_lens" class="visual" type="sphere" size="0.010" pos="0.066 -0.032 0.097" material="lens"/>
          <!-- Eye cameras look along +x: image right is the robot's right (-y), image up is +z. -->
          <camera name="left_eye" class="eye_camera" pos="0.0765 0.032 0.097" xyaxes="0 -1 0 0 0 1"/>
          <camera name="right_eye" class="eye_camera" pos="0.0765 -0.032 0.097" xyaxes="0 -1 0 0 0 1"/>
          <!-- LED panels sit 0.5 mm in front of the face plate. The robot's left brow is on
               the viewer's right. -->
          <!-- Each panel is a body, so its frame is the panel's (MuJoCo re-orients mesh geoms
               to their principal axes): origin at the centre of the LED face, the LEDs in its
               y-z plane, facing +x. -->
          <body name="left_brow_panel" pos="0.0725 0.030 0.125">
            <geom name="left_brow_leds" class="led_panel" mesh="left_brow_panel"/>
          </body>
          <body name="right_brow_panel" pos="0.0725 -0.030 0.125">
            <geom name="right_brow_leds" class="led_panel" mesh="right_brow_panel"/>
          </body>
          <body name="mouth_panel" pos="0.0725 0 0.036">
            <geom name="mouth_leds" class="led_panel" mesh="mouth_panel"/>
          </body>
          <site name="face_center" pos="0.072 0 0.085" size="0.002" group="4"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="head_pan" class="nico_head" joint="head_pan" ctrlrange="-3.12414 3.14159"/>
    <position name="head_tilt" class="nico_head" joint="head_tilt" ctrlrange="-1.55334 1.37881"/>
  </actuator>
</mujoco>
