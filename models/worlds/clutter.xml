<mujoco model="clutter">
  <compiler angle="radian" autolimits="true"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="135" elevation="-45"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="1 1" reflectance="0.1"/>
  </asset>

  <default>
    <default class="obstacle">
      <geom rgba="0.75 0.45 0.25 1"/>
      <default class="crate">
        <geom type="box"/>
      </default>
      <default class="post">
        <geom type="cylinder" rgba="0.45 0.55 0.7 1"/>
      </default>
    </default>
    <site group="5" rgba="0.1 0.9 0.1 0.6"/>
  </default>

  <!--
    clutter: the paper's 30 x 30 m square with boxes and cylinders scattered along the diagonal
    from the start (-12, -12) to the goal (12, 12), some nested in rotated bodies, one lying down.
  -->
  <worldbody>
    <light pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="15 15 0.05" material="groundplane"/>
    <site name="start" type="box" size="0.1 0.05 0.01" pos="-12 -12 0" euler="0 0 0.7854"/>
    <site name="goal" type="sphere" size="0.15" pos="12 12 0"/>

    <body name="obstacles" childclass="obstacle">
      <geom name="post_00" class="post" pos="-8.576 -9.424 0.5" size="0.4 0.5"/>
      <geom name="crate_01" class="crate" pos="-7.849 -6.151 0.4" size="0.5 0.3 0.4" euler="0 0 0.5236"/>
      <geom name="crate_02" class="crate" pos="-4.753 -5.247 0.4" size="0.6 0.6 0.4" euler="0 0 0.1745"/>
      <geom name="post_03" class="post" pos="-5.414 -2.586 0.5" size="0.6 0.5"/>
      <geom name="post_04" class="post" pos="-1.439 -3.561 0.5" size="0.3 0.5"/>
      <geom name="crate_05" class="crate" pos="-1.283 -0.717 0.4" size="0.4 1.0 0.4" euler="0 0 0.7854"/>
      <geom name="crate_06" class="crate" pos="1.914 -0.914 0.4" size="0.7 0.4 0.4" euler="0 0 -0.2618"/>
      <geom name="post_07" class="post" pos="2.066 0.934 0.5" size="0.5 0.5"/>
      <geom name="post_08" class="post" pos="2.293 3.707 0.5" size="0.35 0.5"/>
      <geom name="crate_09" class="crate" pos="4.677 4.323 0.4" size="0.8 0.2 0.4" euler="0 0 -0.3491"/>
      <geom name="crate_10" class="crate" pos="4.586 7.414 0.4" size="0.5 0.9 0.4" euler="0 0 0.0873"/>
      <geom name="post_11" class="post" pos="7.849 6.151 0.5" size="0.45 0.5"/>
      <geom name="crate_12" class="crate" pos="8.146 8.854 0.4" size="0.5 0.5 0.4" euler="0 0 0.5236"/>
      <geom name="post_13" class="post" pos="10.636 9.364 0.5" size="0.3 0.5"/>
      <!-- A log lying on the floor, its axis turned 1.9 rad from the world x axis. -->
      <geom name="log_14" class="post" pos="-10 -4 0.3" size="0.3 1.2" euler="1.5708 0 1.9"/>
      <!-- A rotated shed: two crates and a post placed in the body's own frame. -->
      <body name="shed" pos="-2 7 0" euler="0 0 0.6">
        <geom name="shed_wall_a" class="crate" pos="0 0 0.5" size="1.5 0.15 0.5"/>
        <geom name="shed_wall_b" class="crate" pos="1.35 1.2 0.5" size="0.15 1.05 0.5"/>
        <body name="shed_yard" pos="-1 2 0" euler="0 0 0.3">
          <geom name="shed_post" class="post" pos="0 0 0.6" size="0.25 0.6"/>
        </body>
      </body>
      <geom name="post_15" class="post" pos="6 -6 0.5" size="0.8 0.5"/>
      <geom name="crate_16" class="crate" pos="11 3 0.5" size="1.0 1.0 0.5" euler="0 0 0.4"/>
    </body>
  </worldbody>
</mujoco>
