<mujoco model="paper_env1">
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
    paper_env1: the paper's environment 1, reconstructed (its figures are not in the text): a
    30 x 30 m square of scattered boxes and cylinders between the start (-12, -12) and the goal
    (12, 12). The paper reports 200 iterations / 400 s for the existing method and 150 / 300 s
    for the proposed one.
  -->
  <worldbody>
    <light pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="15 15 0.05" material="groundplane"/>
    <site name="start" type="box" size="0.1 0.05 0.01" pos="-12 -12 0" euler="0 0 0.7854"/>
    <site name="goal" type="sphere" size="0.15" pos="12 12 0"/>

    <body name="obstacles" childclass="obstacle">
      <geom name="post_a" class="post" pos="-8.000 -7.500 0.5" size="0.6 0.5"/>
      <geom name="crate_b" class="crate" pos="-6.000 -4.000 0.5" size="0.8 0.5 0.5" euler="0 0 0.3000"/>
      <geom name="post_c" class="post" pos="-3.500 -4.500 0.5" size="0.5 0.5"/>
      <geom name="crate_d" class="crate" pos="-2.000 -0.500 0.5" size="1.0 0.4 0.5" euler="0 0 -0.5000"/>
      <geom name="post_e" class="post" pos="0.500 -1.500 0.5" size="0.7 0.5"/>
      <geom name="crate_f" class="crate" pos="1.500 2.000 0.5" size="0.6 0.6 0.5" euler="0 0 0.2000"/>
      <geom name="post_g" class="post" pos="4.000 2.500 0.5" size="0.4 0.5"/>
      <geom name="crate_h" class="crate" pos="5.000 5.500 0.5" size="1.2 0.3 0.5" euler="0 0 0.8000"/>
      <geom name="post_i" class="post" pos="7.500 7.000 0.5" size="0.6 0.5"/>
      <geom name="crate_j" class="crate" pos="9.000 10.500 0.5" size="0.5 0.9 0.5" euler="0 0 -0.3000"/>
      <geom name="post_k" class="post" pos="-7.000 2.500 0.5" size="0.5 0.5"/>
      <geom name="crate_l" class="crate" pos="3.000 -4.000 0.5" size="0.7 0.7 0.5" euler="0 0 0.6000"/>
      <geom name="post_m" class="post" pos="10.500 8.000 0.5" size="0.4 0.5"/>
      <geom name="crate_n" class="crate" pos="-9.500 -10.500 0.5" size="0.5 0.5 0.5" euler="0 0 0.4000"/>
    </body>
  </worldbody>
</mujoco>
