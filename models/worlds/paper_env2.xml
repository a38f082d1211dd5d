<mujoco model="paper_env2">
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
    paper_env2: the paper's environment 2, reconstructed: a large 3 x 6 m block beside the goal,
    its face 0.3 m from it, with the robot approaching past a few obstacles. The paper's case where
    the existing method cannot reach the target (GNRON): the block's repulsion outweighs the
    attraction at the goal. The paper reports 190 / 380 s (existing) and 160 / 320 s (proposed).
  -->
  <worldbody>
    <light pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="15 15 0.05" material="groundplane"/>
    <site name="start" type="box" size="0.1 0.05 0.01" pos="-12 -12 0" euler="0 0 0.7854"/>
    <site name="goal" type="sphere" size="0.15" pos="12 11.4 0"/>

    <body name="obstacles" childclass="obstacle">
      <geom name="post_a" class="post" pos="-7.000 -6.500 0.5" size="0.6 0.5"/>
      <geom name="crate_b" class="crate" pos="-3.500 -4.000 0.5" size="0.8 0.5 0.5" euler="0 0 0.4000"/>
      <geom name="post_c" class="post" pos="-1.000 0.000 0.5" size="0.7 0.5"/>
      <geom name="crate_d" class="crate" pos="3.000 2.500 0.5" size="0.6 0.6 0.5" euler="0 0 -0.3000"/>
      <geom name="post_e" class="post" pos="5.000 6.000 0.5" size="0.5 0.5"/>
      <geom name="big_block_beside_goal" class="crate" pos="13.800 11.400 0.75" size="1.5 3.0 0.75"/>
    </body>
  </worldbody>
</mujoco>
