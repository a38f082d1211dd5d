<mujoco model="paper_env3">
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
    paper_env3: the paper's environment 3, reconstructed: polygonal obstacles (squares turned 45
    degrees, a vertex facing the robot) and circles between the start (-12, -12) and the goal
    (12, 12). The paper reports 180 / 360 s (existing) and 170 / 340 s (proposed).
  -->
  <worldbody>
    <light pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="15 15 0.05" material="groundplane"/>
    <site name="start" type="box" size="0.1 0.05 0.01" pos="-12 -12 0" euler="0 0 0.7854"/>
    <site name="goal" type="sphere" size="0.15" pos="12 12 0"/>

    <body name="obstacles" childclass="obstacle">
      <geom name="diamond_a" class="crate" pos="-8.000 -7.000 0.5" size="0.7 0.7 0.5" euler="0 0 0.7854"/>
      <geom name="circle_b" class="post" pos="-5.000 -5.500 0.5" size="0.6 0.5"/>
      <geom name="diamond_c" class="crate" pos="-4.000 -2.000 0.5" size="0.9 0.9 0.5" euler="0 0 0.7854"/>
      <geom name="circle_d" class="post" pos="-1.000 -2.500 0.5" size="0.5 0.5"/>
      <geom name="diamond_e" class="crate" pos="0.500 1.000 0.5" size="0.8 0.8 0.5" euler="0 0 0.7854"/>
      <geom name="circle_f" class="post" pos="3.000 -1.000 0.5" size="0.7 0.5"/>
      <geom name="diamond_g" class="crate" pos="3.500 4.500 0.5" size="0.6 0.6 0.5" euler="0 0 0.7854"/>
      <geom name="circle_h" class="post" pos="6.000 5.500 0.5" size="0.5 0.5"/>
      <geom name="diamond_i" class="crate" pos="8.000 8.500 0.5" size="1.0 1.0 0.5" euler="0 0 0.7854"/>
      <geom name="circle_j" class="post" pos="10.500 9.000 0.5" size="0.4 0.5"/>
      <geom name="diamond_k" class="crate" pos="-1.000 5.000 0.5" size="0.7 0.7 0.5" euler="0 0 0.7854"/>
      <geom name="circle_l" class="post" pos="6.500 1.500 0.5" size="0.6 0.5"/>
    </body>
  </worldbody>
</mujoco>
