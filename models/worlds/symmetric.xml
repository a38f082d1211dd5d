<mujoco model="symmetric">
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
    symmetric: a post exactly on the line from the start to the goal, the robot facing the goal.
    Attraction and repulsion are collinear and opposed: an exactly symmetric field would stall in
    front of the post. The ray ring is symmetric about the line; what breaks the tie is which of
    two mirror rays counts as the post's nearest point (the first by bearing).
  -->
  <worldbody>
    <light pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="10 10 0.05" material="groundplane"/>
    <site name="start" type="box" size="0.1 0.05 0.01" pos="-5 0 0" euler="0 0 0"/>
    <site name="goal" type="sphere" size="0.15" pos="5 0 0"/>

    <body name="obstacles" childclass="obstacle">
      <geom name="post_on_line" class="post" pos="0.000 0.000 0.5" size="0.8 0.5"/>
    </body>
  </worldbody>
</mujoco>
