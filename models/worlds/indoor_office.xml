<mujoco model="indoor_office">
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
    indoor_office: a hand-made office floor of 24 x 12 m inside its outer walls. A corridor
    1.6 m wide runs east along the middle from a dead end at the west wall to a conference
    room; offices open off both sides of it through doors 0.9 m wide (1.0 m into the conference room), and a side corridor
    1.4 m wide runs south to a dead end, with two offices off it. Inner walls are 0.12 m thick,
    the corridor walls 0.15 m, all 0.5 m tall. The robot starts in the north-west office and
    must reach the far south-east office, whose only door is on the side corridor: the office
    next to it, along the main corridor, has no door. The shortest free path is about 24 m.
  -->
  <worldbody>
    <light pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="14 8 0.05" material="groundplane"/>
    <site name="start" type="box" size="0.1 0.05 0.01" pos="-10 3.5 0" euler="0 0 -1.5708"/>
    <site name="goal" type="sphere" size="0.15" pos="6.7 -4.7 0"/>

    <body name="obstacles" childclass="obstacle">
      <!-- Outer walls, 0.25 m thick. -->
      <geom name="outer_north" class="wall" pos="0 6.125 0.25" size="12.25 0.125 0.25"/>
      <geom name="outer_south" class="wall" pos="0 -6.125 0.25" size="12.25 0.125 0.25"/>
      <geom name="outer_west" class="wall" pos="-12.125 0 0.25" size="0.125 6 0.25"/>
      <geom name="outer_east" class="wall" pos="12.125 0 0.25" size="0.125 6 0.25"/>
      <!-- y = 0.8: the corridor's north wall, x -12 to 9; doors centred at x -10, -6, -2, 2,
           6.5. -->
      <geom name="corridor_north_0" class="wall" pos="-11.225 0.8 0.25" size="0.775 0.075 0.25"/>
      <geom name="corridor_north_1" class="wall" pos="-8 0.8 0.25" size="1.55 0.075 0.25"/>
      <geom name="corridor_north_2" class="wall" pos="-4 0.8 0.25" size="1.55 0.075 0.25"/>
      <geom name="corridor_north_3" class="wall" pos="0 0.8 0.25" size="1.55 0.075 0.25"/>
      <geom name="corridor_north_4" class="wall" pos="4.25 0.8 0.25" size="1.8 0.075 0.25"/>
      <geom name="corridor_north_5" class="wall" pos="8.0125 0.8 0.25" size="1.0625 0.075 0.25"/>
      <!-- North offices: walls at x -8, -4, 0, 4. -->
      <geom name="north_office_wall_0" class="wall" pos="-8 3.4 0.25" size="0.06 2.6 0.25"/>
      <geom name="north_office_wall_1" class="wall" pos="-4 3.4 0.25" size="0.06 2.6 0.25"/>
      <geom name="north_office_wall_2" class="wall" pos="0 3.4 0.25" size="0.06 2.6 0.25"/>
      <geom name="north_office_wall_3" class="wall" pos="4 3.4 0.25" size="0.06 2.6 0.25"/>
      <!-- x = 9: the conference room's wall, a door at y -0.5 to 0.5. -->
      <geom name="conference_north" class="wall" pos="9 3.25 0.25" size="0.075 2.75 0.25"/>
      <geom name="conference_south" class="wall" pos="9 -3.25 0.25" size="0.075 2.75 0.25"/>
      <!-- y = -0.8: the corridor's south wall, x -12 to 3 (doors centred at x -10.5, -7, -3, 1)
           and x 4.4 to 9 (no door). -->
      <geom name="corridor_south_0" class="wall" pos="-11.475 -0.8 0.25" size="0.525 0.075 0.25"/>
      <geom name="corridor_south_1" class="wall" pos="-8.75 -0.8 0.25" size="1.3 0.075 0.25"/>
      <geom name="corridor_south_2" class="wall" pos="-5 -0.8 0.25" size="1.55 0.075 0.25"/>
      <geom name="corridor_south_3" class="wall" pos="-1 -0.8 0.25" size="1.55 0.075 0.25"/>
      <geom name="corridor_south_4" class="wall" pos="2.225 -0.8 0.25" size="0.775 0.075 0.25"/>
      <geom name="corridor_south_5" class="wall" pos="6.7 -0.8 0.25" size="2.3 0.075 0.25"/>
      <!-- South offices: walls at x -9, -5, -1. -->
      <geom name="south_office_wall_0" class="wall" pos="-9 -3.4 0.25" size="0.06 2.6 0.25"/>
      <geom name="south_office_wall_1" class="wall" pos="-5 -3.4 0.25" size="0.06 2.6 0.25"/>
      <geom name="south_office_wall_2" class="wall" pos="-1 -3.4 0.25" size="0.06 2.6 0.25"/>
      <!-- The side corridor, x 3 to 4.4, a dead end at the south wall; doors in its east wall
           at y -2.6 to -1.7 and -5.2 to -4.3. -->
      <geom name="side_corridor_west" class="wall" pos="3 -3.4 0.25" size="0.075 2.6 0.25"/>
      <geom name="side_corridor_east_0" class="wall" pos="4.4 -1.25 0.25" size="0.075 0.45 0.25"/>
      <geom name="side_corridor_east_1" class="wall" pos="4.4 -3.45 0.25" size="0.075 0.85 0.25"/>
      <geom name="side_corridor_east_2" class="wall" pos="4.4 -5.6 0.25" size="0.075 0.4 0.25"/>
      <geom name="east_offices_between" class="wall" pos="6.7 -3.4 0.25" size="2.3 0.06 0.25"/>

      <geom name="desk_north_0" class="furniture" pos="-10 5.5 0.375" size="0.8 0.4 0.375"/>
      <geom name="desk_north_2" class="furniture" pos="-2 5.5 0.375" size="0.8 0.4 0.375"/>
      <geom name="desk_north_4" class="furniture" pos="6.5 5.5 0.375" size="1.2 0.4 0.375"/>
      <geom name="desk_south_1" class="furniture" pos="-7 -5.5 0.375" size="0.8 0.4 0.375"/>
      <geom name="desk_south_3" class="furniture" pos="1 -5.5 0.375" size="0.8 0.4 0.375"/>
      <geom name="desk_goal_office" class="furniture" pos="8.5 -4.7 0.375" size="0.4 0.8 0.375"/>
      <geom name="cabinet_corridor" class="furniture" pos="-11.7 0 0.6" size="0.3 0.4 0.6"/>
      <geom name="conference_table" class="furniture" pos="10.5 0 0.375" size="0.7 2.5 0.375"/>
    </body>
  </worldbody>
</mujoco>
