<mujoco model="indoor_apartment">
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
    indoor_apartment: a hand-made apartment of 12 x 10 m inside its outer walls: a bedroom and a
    bathroom off a hallway, and a living room that leads to the kitchen through a 1.2 m
    opening. Inner walls are 0.1 m thick, doors 0.8-0.9 m wide, walls 0.5 m tall. The robot
    starts in the bedroom and must find the kitchen: out through the bedroom door, down the
    hallway (a dead end at both ends), into the living room, round the sofa and table, and up
    into the kitchen. The shortest free path is about 16 m.
  -->
  <worldbody>
    <light pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="8 7 0.05" material="groundplane"/>
    <site name="start" type="box" size="0.1 0.05 0.01" pos="-3 3.5 0" euler="0 0 0"/>
    <site name="goal" type="sphere" size="0.15" pos="4.8 3.1 0"/>

    <body name="obstacles" childclass="obstacle">
      <!-- Outer walls, 0.2 m thick. -->
      <geom name="outer_north" class="wall" pos="0 5.1 0.25" size="6.2 0.1 0.25"/>
      <geom name="outer_south" class="wall" pos="0 -5.1 0.25" size="6.2 0.1 0.25"/>
      <geom name="outer_west" class="wall" pos="-6.1 0 0.25" size="0.1 5 0.25"/>
      <geom name="outer_east" class="wall" pos="6.1 0 0.25" size="0.1 5 0.25"/>
      <!-- x = -1: bedroom and bathroom | hallway; doors at y 2.5-3.4 and -2.4 to -1.6. -->
      <geom name="hall_west_south" class="wall" pos="-1 -3.7 0.25" size="0.05 1.3 0.25"/>
      <geom name="hall_west_middle" class="wall" pos="-1 0.45 0.25" size="0.05 2.05 0.25"/>
      <geom name="hall_west_north" class="wall" pos="-1 4.2 0.25" size="0.05 0.8 0.25"/>
      <!-- y = 0: bedroom | bathroom. -->
      <geom name="bedroom_south" class="wall" pos="-3.5 0 0.25" size="2.5 0.05 0.25"/>
      <!-- x = 1: hallway | living room and kitchen; door at y -3.9 to -3.0. -->
      <geom name="hall_east_south" class="wall" pos="1 -4.45 0.25" size="0.05 0.55 0.25"/>
      <geom name="hall_east_north" class="wall" pos="1 1 0.25" size="0.05 4 0.25"/>
      <!-- y = 1: living room | kitchen; an opening at x 4.2-5.4. -->
      <geom name="kitchen_south_west" class="wall" pos="2.6 1 0.25" size="1.6 0.05 0.25"/>
      <geom name="kitchen_south_east" class="wall" pos="5.7 1 0.25" size="0.3 0.05 0.25"/>

      <geom name="bed" class="furniture" pos="-5.025 0.9 0.25" size="0.925 0.8 0.25"/>
      <geom name="wardrobe" class="furniture" pos="-5.65 4.075 0.5" size="0.3 0.875 0.5"/>
      <geom name="bathtub" class="furniture" pos="-5.125 -4.575 0.25" size="0.825 0.375 0.25"/>
      <geom name="washbasin" class="furniture" pos="-3 -4.75 0.4" size="0.4 0.2 0.4"/>
      <geom name="shoe_cabinet" class="furniture" pos="0.7 4.225 0.5" size="0.25 0.725 0.5"/>
      <geom name="sofa" class="furniture" pos="3 -4.5 0.25" size="1 0.4 0.25"/>
      <geom name="coffee_table" class="furniture" pos="3 -2.7 0.2" size="0.5 0.3 0.2"/>
      <geom name="dining_table" class="furniture" pos="4.6 -1.1 0.375" size="0.6 0.5 0.375"/>
      <geom name="kitchen_counter" class="furniture" pos="3.5 4.65 0.45" size="2.45 0.3 0.45"/>
      <geom name="kitchen_island" class="furniture" pos="3.1 2.6 0.45" size="0.6 0.4 0.45"/>
    </body>
  </worldbody>
</mujoco>
