<mujoco model="indoor_maze">
  <compiler angle="radian" autolimits="true"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="135" elevation="-60"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="1 1" reflectance="0.1"/>
  </asset>

  <default>
    <default class="obstacle">
      <geom type="box" rgba="0.75 0.45 0.25 1"/>
      <default class="wall">
        <geom rgba="0.82 0.8 0.76 1"/>
      </default>
      <default class="furniture">
        <geom rgba="0.55 0.38 0.25 1"/>
      </default>
    </default>
    <site group="5" rgba="0.1 0.9 0.1 0.6"/>
  </default>

  <!--
    indoor_maze: a hand-made maze of 6 x 6 cells, 1.5 m apart, inside outer walls 9 x 9 m.
    Walls are 0.15 m thick (0.2 m outside) and 0.5 m tall, so a corridor is 1.35-1.43 m wide.
    It is a perfect maze: one way from the start in the north-west corner to the goal in the
    south-east corner, 22 cells long, and two branches that end blind, the larger one of
    eleven cells turning off early and heading the same way as the goal. The shortest free
    path is about 24 m.
  -->
  <worldbody>
    <light pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="6 6 0.05" material="groundplane"/>
    <site name="start" type="box" size="0.1 0.05 0.01" pos="-3.75 3.75 0" euler="0 0 0"/>
    <site name="goal" type="sphere" size="0.15" pos="3.75 -3.75 0"/>

    <body name="obstacles" childclass="obstacle">
      <geom name="outer_north" class="wall" pos="0 4.6 0.25" size="4.7 0.1 0.25"/>
      <geom name="outer_south" class="wall" pos="0 -4.6 0.25" size="4.7 0.1 0.25"/>
      <geom name="outer_west" class="wall" pos="-4.6 0 0.25" size="0.1 4.5 0.25"/>
      <geom name="outer_east" class="wall" pos="4.6 0 0.25" size="0.1 4.5 0.25"/>
      <geom name="maze_wall_00" class="wall" pos="-3.75 3 0.25" size="0.825 0.075 0.25"/>
      <geom name="maze_wall_01" class="wall" pos="2.25 3 0.25" size="0.825 0.075 0.25"/>
      <geom name="maze_wall_02" class="wall" pos="-2.25 1.5 0.25" size="0.825 0.075 0.25"/>
      <geom name="maze_wall_03" class="wall" pos="-0.75 0 0.25" size="0.825 0.075 0.25"/>
      <geom name="maze_wall_04" class="wall" pos="2.25 0 0.25" size="0.825 0.075 0.25"/>
      <geom name="maze_wall_05" class="wall" pos="0.75 -1.5 0.25" size="0.825 0.075 0.25"/>
      <geom name="maze_wall_06" class="wall" pos="3.75 -1.5 0.25" size="0.825 0.075 0.25"/>
      <geom name="maze_wall_07" class="wall" pos="-3 -3 0.25" size="1.575 0.075 0.25"/>
      <geom name="maze_wall_08" class="wall" pos="2.25 -3 0.25" size="0.825 0.075 0.25"/>
      <geom name="maze_wall_09" class="wall" pos="-3 0 0.25" size="0.075 1.575 0.25"/>
      <geom name="maze_wall_10" class="wall" pos="-1.5 3 0.25" size="0.075 1.575 0.25"/>
      <geom name="maze_wall_11" class="wall" pos="-1.5 -1.5 0.25" size="0.075 1.575 0.25"/>
      <geom name="maze_wall_12" class="wall" pos="0 1.5 0.25" size="0.075 1.575 0.25"/>
      <geom name="maze_wall_13" class="wall" pos="0 -3.75 0.25" size="0.075 0.825 0.25"/>
      <geom name="maze_wall_14" class="wall" pos="1.5 0 0.25" size="0.075 3.075 0.25"/>
      <geom name="maze_wall_15" class="wall" pos="3 2.25 0.25" size="0.075 0.825 0.25"/>
      <geom name="maze_wall_16" class="wall" pos="3 -3.75 0.25" size="0.075 0.825 0.25"/>
    </body>
  </worldbody>
</mujoco>
