<!-- The NICO head on a neutral backdrop, lit for software rendering: no shadows, no
     reflections, no multisampling. Cameras: front (frames the face), three_quarter, wide;
     the eye cameras belong to the robot (nico_head.xml). -->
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
  </asset>

  <worldbody>
    <light name="key" pos="1.2 0.8 1.2" dir="-1 -0.6 -0.9" directional="true" castshadow="false" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>
    <light name="fill" pos="1.2 -1 0.5" dir="-1 0.9 -0.3" directional="true" castshadow="false" diffuse="0.2 0.2 0.22" specular="0 0 0"/>
    <geom name="backdrop" type="box" size="0.01 1.5 1.0" pos="-0.6 0 0.3" material="backdrop" contype="0" conaffinity="0"/>
    <camera name="front" pos="0.52 0 0.19" xyaxes="0 1 0 -0.04 0 1" fovy="25"/>
    <camera name="three_quarter" pos="0.46 0.34 0.27" xyaxes="-0.594 0.804 0 -0.132 -0.097 0.986" fovy="32"/>
    <camera name="wide" pos="1.1 0 0.3" xyaxes="0 1 0 -0.1 0 1" fovy="35"/>
  </worldbody>
</mujoco>
