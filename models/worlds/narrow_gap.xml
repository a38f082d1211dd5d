<mujoco model="narrow_gap">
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
    narrow_gap: two posts across the direct line with a 0.9 m gap between them, less than twice
    rho0 (1.0 m): their repulsion zones overlap, so the field pushes back at the gap even though
    the 0.4 m robot fits through with 0.25 m to spare on each side.
  -->
  <worldbody>
    <light pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="10 10 0.05" material="groundplane"/>
    <site name="start" type="box" size="0.1 0.05 0.01" pos="-5 0 0" euler="0 0 0"/>
    <site name="goal" type="sphere" size="0.15" pos="5 0 0"/>

    <body name="obstacles" childclass="obstacle">
      <geom name="gap_left" class="post" pos="0.000 0.950 0.5" size="0.5 0.5"/>
      <geom name="gap_right" class="post" pos="0.000 -0.950 0.5" size="0.5 0.5"/>
    </body>
  </worldbody>
</mujoco>
