<!-- The NICO head on a neutral backdrop, lit for software rendering: no shadows, no
     reflections, no multisampling. Cameras: front (frames the face), three_quarter, wide;
     the eye cameras belong to the robot (nico_head.xml). In front of the head, beyond the
     viewing cameras (x > 1.2 m, so the face views are unchanged), the room its eyes see: a
     floor, walls, a table and a seated person-sized stand-in at the table's far side. -->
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
    <material name="person_hair" rgba="0.2 0.14 0.1 1" specular="0" shininess="0"/>
  </asset>

  <worldbody>
    <light name="key" pos="1.2 0.8 1.2" dir="-1 -0.6 -0.9" directional="true" castshadow="false" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>
    <light name="fill" pos="1.2 -1 0.5" dir="-1 0.9 -0.3" directional="true" castshadow="false" diffuse="0.2 0.2 0.22" specular="0 0 0"/>
    <geom name="backdrop" type="box" size="0.01 1.5 1.0" pos="-0.6 0 0.3" material="backdrop" contype="0" conaffinity="0"/>
    <!-- The lab in front of NICO (what the eye cameras see); nothing here collides. -->
    <body name="room">
      <geom name="room_floor" type="plane" size="2.2 2.5 0.01" pos="2.0 0 -0.62" material="room_floor" contype="0" conaffinity="0"/>
      <geom name="room_ceiling" type="box" size="2.2 2.5 0.02" pos="2.0 0 1.98" material="room_wall" contype="0" conaffinity="0"/>
      <geom name="room_wall_far" type="box" size="0.02 2.5 1.3" pos="4.2 0 0.68" material="room_wall" contype="0" conaffinity="0"/>
      <geom name="room_wall_left" type="box" size="2.2 0.02 1.3" pos="2.0 2.5 0.68" material="room_wall" contype="0" conaffinity="0"/>
      <geom name="room_wall_right" type="box" size="2.2 0.02 1.3" pos="2.0 -2.5 0.68" material="room_wall" contype="0" conaffinity="0"/>
      <geom name="table_top" type="box" size="0.35 0.6 0.02" pos="1.75 0 -0.05" material="room_table" contype="0" conaffinity="0"/>
      <geom name="table_leg_1" type="cylinder" size="0.025 0.275" pos="1.45 0.5 -0.345" material="room_table" contype="0" conaffinity="0"/>
      <geom name="table_leg_2" type="cylinder" size="0.025 0.275" pos="1.45 -0.5 -0.345" material="room_table" contype="0" conaffinity="0"/>
      <geom name="table_leg_3" type="cylinder" size="0.025 0.275" pos="2.05 0.5 -0.345" material="room_table" contype="0" conaffinity="0"/>
      <geom name="table_leg_4" type="cylinder" size="0.025 0.275" pos="2.05 -0.5 -0.345" material="room_table" contype="0" conaffinity="0"/>
      <!-- A seated adult across the table: torso, shoulders, neck and head at about eye height. -->
      <geom name="person_torso" type="capsule" size="0.17 0.22" pos="2.35 0 0.12" material="person_shirt" contype="0" conaffinity="0"/>
      <geom name="person_shoulders" type="capsule" size="0.07" fromto="2.35 -0.19 0.4 2.35 0.19 0.4" material="person_shirt" contype="0" conaffinity="0"/>
      <geom name="person_neck" type="cylinder" size="0.05 0.05" pos="2.35 0 0.52" material="person_skin" contype="0" conaffinity="0"/>
      <geom name="person_head" type="ellipsoid" size="0.095 0.08 0.115" pos="2.35 0 0.66" material="person_skin" contype="0" conaffinity="0"/>
      <geom name="person_hair" type="ellipsoid" size="0.1 0.085 0.07" pos="2.37 0 0.73" material="person_hair" contype="0" conaffinity="0"/>
    </body>
    <camera name="front" pos="0.52 0 0.19" xyaxes="0 1 0 -0.04 0 1" fovy="25"/>
    <camera name="three_quarter" pos="0.46 0.34 0.27" xyaxes="-0.594 0.804 0 -0.132 -0.097 0.986" fovy="32"/>
    <camera name="wide" pos="1.1 0 0.3" xyaxes="0 1 0 -0.1 0 1" fovy="35"/>
  </worldbody>
</mujoco>
