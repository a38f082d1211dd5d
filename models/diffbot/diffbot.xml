<!--
  diffbot: a small differential-drive robot with a 360-degree ring of 36 rangefinders.

  Frames follow REP-103: x forward, y left, z up; SI units throughout.
  The chassis origin (base_link) sits on the wheel axle, 0.05 m above the ground.
  See README.md beside this file for the dimensions.
-->
<mujoco model="diffbot">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast"/>

  <custom>
    <!-- Largest wheel angular acceleration the drive may command [rad/s^2]. -->
    <numeric name="wheel_accel_limit" data="40"/>
    <!-- The tracker's process noise, the movers' acceleration it allows for [m/s^2]: its 36
         rays put few hits on a mover, so the filter leans more on its motion than on them. -->
    <numeric name="track_accel" data="1.5"/>
  </custom>

  <default>
    <default class="diffbot">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom group="3"/>
      </default>
      <default class="wheel">
        <joint type="hinge" axis="0 1 0" damping="0.001"/>
        <geom type="cylinder" size="0.05 0.015" zaxis="0 1 0" mass="0.2" friction="1.0 0.005 0.0001"
          rgba="0.1 0.1 0.1 1"/>
        <velocity kv="1.0" ctrlrange="-20 20" forcerange="-2 2"/>
      </default>
      <default class="caster">
        <!-- priority="1" makes this geom's zero friction win over the floor's: no drag. -->
        <geom type="sphere" size="0.02" priority="1" friction="0 0 0" condim="1" mass="0.05"
          rgba="0.6 0.6 0.6 1"/>
      </default>
      <default class="footprint">
        <!-- The circle the robot fits in: a non-colliding, massless cylinder used for clearance. -->
        <geom type="cylinder" size="0.2 0.1" pos="0 0 0.05" contype="0" conaffinity="0" group="4"
          density="0" rgba="0.2 0.6 1 0.15"/>
      </default>
      <default class="ray">
        <site type="sphere" size="0.005" group="4" rgba="1 0.5 0 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="chassis" pos="0 0 0.05" childclass="diffbot">
      <freejoint name="root"/>
      <geom name="chassis" class="collision" type="cylinder" size="0.13 0.03" pos="0 0 0.02" mass="2.5"
        rgba="0.85 0.85 0.9 1"/>
      <geom name="mast" class="collision" type="cylinder" size="0.04 0.03" pos="0 0 0.10" mass="0.2"
        rgba="0.2 0.2 0.25 1"/>
      <!-- What a camera shows of the two above (group 3 is hidden): massless, colliding with
           nothing, and on the rays' own body, so neither the physics nor the rays see them. -->
      <geom name="chassis_visual" class="visual" type="cylinder" size="0.13 0.03" pos="0 0 0.02"
        rgba="0.85 0.85 0.9 1"/>
      <geom name="mast_visual" class="visual" type="cylinder" size="0.04 0.03" pos="0 0 0.10"
        rgba="0.2 0.2 0.25 1"/>
      <geom name="front_marker" class="visual" type="box" size="0.03 0.01 0.002" pos="0.09 0 0.052"
        rgba="0.9 0.2 0.1 1"/>
      <geom name="front_caster" class="caster" pos="0.10 0 -0.03"/>
      <geom name="rear_caster" class="caster" pos="-0.10 0 -0.03"/>
      <geom name="footprint" class="footprint"/>
      <site name="base_link" pos="0 0 0" size="0.01" group="4"/>
      <site name="laser" pos="0 0 0.15" size="0.01" group="4"/>
      <!-- 36 rays, 10 degrees apart, starting straight ahead and turning counter-clockwise. -->
      <replicate count="36" euler="0 0 0.17453292519943295" sep="_">
        <site name="ray" class="ray" pos="0 0 0.15" zaxis="1 0 0"/>
      </replicate>

      <body name="left_wheel" pos="0 0.155 0">
        <joint name="left_wheel_joint" class="wheel"/>
        <geom name="left_wheel" class="wheel"/>
      </body>
      <body name="right_wheel" pos="0 -0.155 0">
        <joint name="right_wheel_joint" class="wheel"/>
        <geom name="right_wheel" class="wheel"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_wheel" class="wheel" joint="left_wheel_joint"/>
    <velocity name="right_wheel" class="wheel" joint="right_wheel_joint"/>
  </actuator>

  <sensor>
    <rangefinder name="ray" site="ray" cutoff="5"/>
  </sensor>
</mujoco>
