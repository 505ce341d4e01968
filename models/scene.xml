<!-- A demo scene: the mouse on a maze floor before a classic wall and post.
     Collision bits as in mousesim.world: the floor is contype 1 (tyres, skids), walls and
     posts contype 2 (chassis, wheel rims). -->
<mujoco model="mouse scene">
  <include file="mouse.xml"/>

  <statistic center="0.1 0 0.02" extent="0.4"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-25"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
             height="3072"/>
    <material name="floor" rgba="0.12 0.12 0.12 1"/>
    <material name="wall" rgba="0.95 0.95 0.95 1"/>
    <material name="wall_top" rgba="0.8 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0.5 0.5 0.01" material="floor"/>
    <!-- a classic wall (12 mm thick, 50 mm high) 90 mm ahead of the mouse's axle -->
    <geom name="wall_demo" type="box" size="0.006 0.09 0.025" pos="0.096 0 0.025" material="wall"
          contype="2" conaffinity="2"/>
    <geom name="post_demo" type="box" size="0.006 0.006 0.025" pos="0.096 0.096 0.025"
          material="wall_top" contype="2" conaffinity="2"/>
  </worldbody>
</mujoco>
