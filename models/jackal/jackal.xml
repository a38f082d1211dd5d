<!--
  jackal: a differential-drive robot the size of a Clearpath Jackal (0.508 m long, 0.430 m wide,
  top speed 2 m/s), with a 270-degree fan of 73 rangefinders reaching 10 m at its front, like the
  Hokuyo UST-10 the BARN challenge uses. Two drive wheels on the middle axle and two casters
  stand in for the Jackal's four skid-steered wheels.

  Frames follow REP-103: x forward, y left, z up; SI units throughout.
  The chassis origin (base_link) sits on the wheel axle, 0.098 m above the ground.
-->
<mujoco model="jackal">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast"/>

  <custom>
    <!-- Largest wheel angular acceleration the drive may command [rad/s^2] (2 m/s^2 at the rim). -->
    <numeric name="wheel_accel_limit" data="20"/>
  </custom>

  <default>
    <default class="jackal">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom group="3"/>
      </default>
      <default class="wheel">
        <joint type="hinge" axis="0 1 0" damping="0.01"/>
        <!-- A narrow contact cylinder: a wide one scrubs across its width when turning. -->
        <geom type="cylinder" size="0.098 0.01" zaxis="0 1 0" mass="0.5" friction="1.0 0.005 0.0001"
          rgba="0.1 0.1 0.1 1"/>
        <velocity kv="5" ctrlrange="-20.4 20.4" forcerange="-12 12"/>
      </default>
      <default class="caster">
        <!-- priority="1" makes this geom's zero friction win over the floor's: no drag. -->
        <geom type="sphere" size="0.03" priority="1" friction="0 0 0" condim="1" mass="0.1"
          rgba="0.6 0.6 0.6 1"/>
      </default>
      <default class="footprint">
        <!-- The robot's outline: a non-colliding, massless box used for clearance. -->
        <geom type="box" size="0.254 0.215 0.125" pos="0 0 0.027" contype="0" conaffinity="0"
          group="4" density="0" rgba="0.2 0.6 1 0.15"/>
      </default>
      <default class="ray">
        <site type="sphere" size="0.005" group="4" rgba="1 0.5 0 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="chassis" pos="0 0 0.098" childclass="jackal">
      <freejoint name="root"/>
      <geom name="chassis" class="collision" type="box" size="0.254 0.14 0.055" pos="0 0 0.02"
        mass="15" rgba="0.95 0.75 0.1 1"/>
      <geom name="laser_mount" class="collision" type="box" size="0.04 0.04 0.06" pos="0.15 0 0.135"
        mass="0.5" rgba="0.2 0.2 0.25 1"/>
      <geom name="front_marker" class="visual" type="box" size="0.03 0.01 0.002" pos="0.2 0 0.077"
        rgba="0.9 0.2 0.1 1"/>
      <geom name="front_caster" class="caster" pos="0.2 0 -0.068"/>
      <geom name="rear_caster" class="caster" pos="-0.2 0 -0.068"/>
      <geom name="footprint" class="footprint"/>
      <site name="base_link" pos="0 0 0" size="0.01" group="4"/>
      <site name="laser" pos="0.15 0 0.2" size="0.01" group="4"/>
      <!-- 73 rays, 3.75 degrees apart, from 135 degrees right to 135 degrees left. -->
      <frame pos="0.15 0 0.2" euler="0 0 -2.356194490192345">
        <replicate count="73" euler="0 0 0.06544984694978735" sep="_">
          <site name="ray" class="ray" zaxis="1 0 0"/>
        </replicate>
      </frame>

      <body name="left_wheel" pos="0 0.185 0">
        <joint name="left_wheel_joint" class="wheel"/>
        <geom name="left_wheel" class="wheel"/>
        <geom name="left_tyre" class="visual" type="cylinder" size="0.098 0.03" zaxis="0 1 0"
          rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="right_wheel" pos="0 -0.185 0">
        <joint name="right_wheel_joint" class="wheel"/>
        <geom name="right_wheel" class="wheel"/>
        <geom name="right_tyre" class="visual" type="cylinder" size="0.098 0.03" zaxis="0 1 0"
          rgba="0.1 0.1 0.1 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_wheel" class="wheel" joint="left_wheel_joint"/>
    <velocity name="right_wheel" class="wheel" joint="right_wheel_joint"/>
  </actuator>

  <sensor>
    <rangefinder name="ray" site="ray" cutoff="10"/>
  </sensor>
</mujoco>
