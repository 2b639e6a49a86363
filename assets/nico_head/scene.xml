<!-- The NICO head on a neutral backdrop, lit for software rendering: no shadows, no
     reflections, no multisampling. Cameras: front (frames the face), three_quarter, wide;
     the eye cameras belong to the robot (nico_head.xml). In front of the head, beyond the
     viewing cameras (x > 1.2 m, so the face views are unchanged), the room its eyes see: a
     floor, walls and a ceiling. Across the table sits the participant, a stand-in whose
     face is a screen that plays their clip (nicosim.eyes): the table and the stand-in are in
     geom group 4, drawn only for the eye cameras, so the viewing cameras' renders of NICO's
     face stay exactly as they were. nicosim.eyes seats the stand-in (a mocap body) and aims
     the participant's light at run time; the positions below are the default seat, 1.0 m
     in front of the left eye. -->
<mujoco model="nico_head scene">
  <include file="nico_head.xml"/>

  <statistic center="0 0 0.17" extent="0.35"/>

  <visual>
    <!-- 32 x 8 tessellation: round enough at 640x480, a third fewer triangles than the
         default, which a software rasteriser pays for per frame. -->
    <quality shadowsize="0" offsamples="0" numslices="32" numstacks="8"/>
    <global offwidth="1280" offheight="960" azimuth="180" elevation="-5"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
    <rgba haze="0.85 0.86 0.88 1"/>
    <map znear="0.01" zfar="20"/>
  </visual>

  <asset>
    <material name="backdrop" rgba="0.74 0.76 0.79 1" specular="0" shininess="0" reflectance="0"/>
    <texture name="floor_tiles" type="2d" builtin="checker" width="64" height="64" rgb1="0.55 0.5 0.44" rgb2="0.47 0.43 0.38"/>
    <material name="room_floor" texture="floor_tiles" texrepeat="8 8" specular="0" shininess="0"/>
    <material name="room_wall" rgba="0.86 0.84 0.78 1" specular="0" shininess="0"/>
    <material name="room_table" rgba="0.52 0.36 0.22 1" specular="0.1" shininess="0.1"/>
    <material name="person_skin" rgba="0.85 0.68 0.56 1" specular="0" shininess="0"/>
    <material name="person_shirt" rgba="0.2 0.35 0.6 1" specular="0" shininess="0"/>
    <!-- The participant's clip, written frame by frame at run time (nicosim.eyes.video):
         640 x 480 texels, 4:3 like the clips; lit like any surface of the room. -->
    <texture name="participant_video" type="2d" builtin="flat" width="640" height="480" rgb1="0.5 0.5 0.5"/>
    <material name="participant_video" texture="participant_video" specular="0" shininess="0"/>
    <!-- The stand-in's face screen, 0.40 m x 0.30 m facing the robot (-x): a head and
         shoulders framing, so a clip's face of about half the frame's height is life-size.
         Vertices as NICO sees them: bottom-left, bottom-right, top-right, top-left. -->
    <mesh name="participant_screen" inertia="shell"
          vertex="0 0.2 -0.15  0 -0.2 -0.15  0 -0.2 0.15  0 0.2 0.15"
          texcoord="0 1  1 1  1 0  0 0" face="0 1 2  0 2 3"/>
  </asset>

  <default>
    <default class="participant">
      <geom group="4" contype="0" conaffinity="0" density="0"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="1.2 0.8 1.2" dir="-1 -0.6 -0.9" directional="true" castshadow="false" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>
    <light name="fill" pos="1.2 -1 0.5" dir="-1 0.9 -0.3" directional="true" castshadow="false" diffuse="0.2 0.2 0.22" specular="0 0 0"/>
    <geom name="backdrop" type="box" size="0.01 1.5 1.0" pos="-0.6 0 0.3" material="backdrop" contype="0" conaffinity="0"/>
    <!-- The lab in front of NICO (what the eye cameras see); nothing here collides. -->
    <body name="room">
      <!-- A plane's third size is its rendering grid: 0.5 m, not 1 cm (220,000 quads that
           took nearly half the eye view's render time on a software rasteriser). -->
      <geom name="room_floor" type="plane" size="2.2 2.5 0.5" pos="2.0 0 -0.62" material="room_floor" contype="0" conaffinity="0"/>
      <geom name="room_ceiling" type="box" size="2.2 2.5 0.02" pos="2.0 0 1.98" material="room_wall" contype="0" conaffinity="0"/>
      <geom name="room_wall_far" type="box" size="0.02 2.5 1.3" pos="4.2 0 0.68" material="room_wall" contype="0" conaffinity="0"/>
      <geom name="room_wall_left" type="box" size="2.2 0.02 1.3" pos="2.0 2.5 0.68" material="room_wall" contype="0" conaffinity="0"/>
      <geom name="room_wall_right" type="box" size="2.2 0.02 1.3" pos="2.0 -2.5 0.68" material="room_wall" contype="0" conaffinity="0"/>
    </body>
    <!-- The table between NICO and the participant, and the participant (nicosim.eyes). -->
    <body name="table" childclass="participant">
      <geom name="table_top" type="box" size="0.3 0.6 0.02" pos="0.62 0 -0.08" material="room_table"/>
      <geom name="table_leg_1" type="cylinder" size="0.025 0.26" pos="0.37 0.55 -0.36" material="room_table"/>
      <geom name="table_leg_2" type="cylinder" size="0.025 0.26" pos="0.37 -0.55 -0.36" material="room_table"/>
      <geom name="table_leg_3" type="cylinder" size="0.025 0.26" pos="0.87 0.55 -0.36" material="room_table"/>
      <geom name="table_leg_4" type="cylinder" size="0.025 0.26" pos="0.87 -0.55 -0.36" material="room_table"/>
    </body>
    <!-- The participant: its frame is the centre of the face screen. -->
    <body name="participant" mocap="true" pos="1.0765 0.032 0.197" childclass="participant">
      <geom name="participant_screen" type="mesh" mesh="participant_screen" material="participant_video"/>
      <geom name="participant_back" type="box" size="0.01 0.2 0.15" pos="0.012 0 0" material="person_skin"/>
      <geom name="participant_neck" type="cylinder" size="0.05 0.04" pos="0.05 0 -0.19" material="person_skin"/>
      <geom name="participant_shoulders" type="capsule" size="0.07" fromto="0.06 -0.19 -0.3 0.06 0.19 -0.3" material="person_shirt"/>
      <geom name="participant_torso" type="capsule" size="0.17 0.2" pos="0.06 0 -0.55" material="person_shirt"/>
    </body>
    <!-- Lights the participant's face from above NICO's side (aimed at run time); its cone
         ends well before NICO, so the robot's face is lit as before. -->
    <light name="participant_light" pos="0.5765 0.032 0.697" dir="1 0 -1" cutoff="30" exponent="1" castshadow="false" ambient="0 0 0" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <camera name="front" pos="0.52 0 0.19" xyaxes="0 1 0 -0.04 0 1" fovy="25"/>
    <camera name="three_quarter" pos="0.46 0.34 0.27" xyaxes="-0.594 0.804 0 -0.132 -0.097 0.986" fovy="32"/>
    <camera name="wide" pos="1.1 0 0.3" xyaxes="0 1 0 -0.1 0 1" fovy="35"/>
  </worldbody>
</mujoco>
