<!--
  jackal: the Clearpath Jackal as Gazebo's URDF (jackal_description) collides, the robot of the
  BARN benchmark: a 0.420 x 0.310 x 0.184 m chassis box on four skid-steered wheels (r 0.098 m,
  0.040 m wide, wheelbase 0.262 m, track 0.3756 m), 0.458 x 0.416 m overall, 2.0 m/s and
  4.0 rad/s at most, with a 270-degree fan of 73 rangefinders reaching 10 m at its front (the
  Hokuyo UST-10's field of view and range).

  Frames follow REP-103: x forward, y left, z up; SI units throughout. The chassis origin
  (base_link, URDF chassis_link) is 0.0635 m above the ground, 0.0345 m below the wheel axles.
  See README.md beside this file for the dimensions and what differs from Gazebo.
-->
<mujoco model="jackal">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="implicitfast"/>

  <custom>
    <!-- Largest wheel angular acceleration the drive may command [rad/s^2] (2 m/s^2 at the rim). -->
    <numeric name="wheel_accel_limit" data="20"/>
    <!-- Largest yaw rate of the Jackal's controller [rad/s] (jackal_control: 4.0). -->
    <numeric name="max_yaw_rate" data="4"/>
  </custom>

  <default>
    <default class="jackal">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom group="3"/>
      </default>
      <default class="drive">
        <!-- The two drive wheels on the middle axle, 0.01 m wide contact discs so that turning
             does not scrub (not drawn: group 4). -->
        <!-- armature: the geared motor's reflected rotor inertia [kg m^2]. Without it the
             servo drives a 0.3 kg disc, and the chassis rocks in yaw on the wheels' soft
             contact (up to 0.04 rad off the commanded turn within one 20 ms update, 13 mm at
             a corner; with it, 0.001 rad). -->
        <joint type="hinge" axis="0 1 0" damping="0.01" armature="0.05"/>
        <geom type="cylinder" size="0.098 0.005" zaxis="0 1 0" mass="0.3" friction="1.0 0.005 0.0001"
          group="4" rgba="0.3 0.3 0.3 1"/>
        <!-- 20.41 rad/s is 2.0 m/s at the rim. -->
        <velocity kv="30" ctrlrange="-20.41 20.41" forcerange="-20 20"/>
      </default>
      <default class="wheel">
        <!-- Gazebo's four wheels, drawn: each turns with its side's drive wheel (a joint
             equality), for the picture only, so they do not collide. -->
        <joint type="hinge" axis="0 1 0" damping="0"/>
        <geom type="cylinder" size="0.098 0.02" zaxis="0 1 0" mass="0.477" contype="0"
          conaffinity="0" rgba="0.1 0.1 0.1 1"/>
      </default>
      <default class="wheel_contact">
        <!-- Gazebo's four wheels as they collide: fixed to the chassis and frictionless
             (priority="1" makes the zero friction win over the floor's), so they carry the
             robot without dragging. Apart from the turning wheels above: a joint equality on a
             body in contact with the floor now and then jerked its drive wheel's speed (5 jumps
             of over 2 rad/s in one 147 s indoor run; the Jackal could not brake and touched a
             wall). Massless, not drawn (group 3). -->
        <geom type="cylinder" size="0.098 0.02" zaxis="0 1 0" mass="0" priority="1"
          friction="0 0 0" condim="1" group="3" rgba="0.1 0.1 0.1 0.3"/>
      </default>
      <default class="bumper">
        <!-- Fills the chassis-and-wheels outline above the chassis floor, so that the collision
             shape seen from above is exactly the footprint box. priority="1" makes its zero
             friction win over an obstacle's. Never touches the ground. Group 4: not drawn. -->
        <geom type="box" priority="1" friction="0 0 0" condim="1" density="0" group="4"
          rgba="0.2 0.6 1 0.1"/>
      </default>
      <default class="footprint">
        <!-- The robot's outline: a non-colliding, massless box used for clearance. -->
        <geom type="box" size="0.229 0.2078 0.12375" pos="0 0 0.06025" contype="0" conaffinity="0"
          group="4" density="0" rgba="0.2 0.6 1 0.15"/>
      </default>
      <default class="ray">
        <site type="sphere" size="0.005" group="4" rgba="1 0.5 0 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="chassis" pos="0 0 0.0635" childclass="jackal">
      <freejoint name="root"/>
      <geom name="chassis" class="collision" type="box" size="0.21 0.155 0.092" pos="0 0 0.092"
        mass="15.423" rgba="0.12 0.12 0.12 1"/>
      <geom name="top_plate" class="visual" type="box" size="0.19 0.14 0.003" pos="0 0 0.187"
        rgba="0.95 0.75 0.1 1"/>
      <geom name="laser_mount" class="collision" type="box" size="0.04 0.05 0.04" pos="0.12 0 0.224"
        mass="0.5" rgba="0.2 0.2 0.25 1"/>
      <geom name="laser" class="visual" type="cylinder" size="0.03 0.02" pos="0.12 0 0.284"
        rgba="0.1 0.1 0.12 1"/>
      <!-- What a camera shows of the chassis and the laser mount (group 3 is hidden):
           massless, colliding with nothing, and on the rays' own body, so neither the physics
           nor the rays see them. -->
      <geom name="chassis_visual" class="visual" type="box" size="0.21 0.155 0.092" pos="0 0 0.092"
        rgba="0.12 0.12 0.12 1"/>
      <geom name="laser_mount_visual" class="visual" type="box" size="0.04 0.05 0.04"
        pos="0.12 0 0.224" rgba="0.2 0.2 0.25 1"/>
      <geom name="bumper" class="bumper" size="0.229 0.2078 0.092" pos="0 0 0.092"/>
      <geom name="footprint" class="footprint"/>
      <geom name="front_left_wheel_contact" class="wheel_contact" pos="0.131 0.1878 0.0345"/>
      <geom name="rear_left_wheel_contact" class="wheel_contact" pos="-0.131 0.1878 0.0345"/>
      <geom name="front_right_wheel_contact" class="wheel_contact" pos="0.131 -0.1878 0.0345"/>
      <geom name="rear_right_wheel_contact" class="wheel_contact" pos="-0.131 -0.1878 0.0345"/>
      <site name="base_link" pos="0 0 0" size="0.01" group="4"/>
      <site name="laser" pos="0.12 0 0.284" size="0.01" group="4"/>
      <!-- 73 rays, 3.75 degrees apart, from 135 degrees right to 135 degrees left. -->
      <frame pos="0.12 0 0.284" euler="0 0 -2.356194490192345">
        <replicate count="73" euler="0 0 0.06544984694978735" sep="_">
          <site name="ray" class="ray" zaxis="1 0 0"/>
        </replicate>
      </frame>

      <body name="left_wheel" pos="0 0.1878 0.0345">
        <joint name="left_wheel_joint" class="drive"/>
        <geom name="left_wheel" class="drive"/>
      </body>
      <body name="right_wheel" pos="0 -0.1878 0.0345">
        <joint name="right_wheel_joint" class="drive"/>
        <geom name="right_wheel" class="drive"/>
      </body>
      <body name="front_left_wheel" pos="0.131 0.1878 0.0345">
        <joint name="front_left_wheel_joint" class="wheel"/>
        <geom name="front_left_wheel" class="wheel"/>
        <geom name="front_left_spoke" class="visual" type="box" size="0.07 0.021 0.012"
          rgba="0.95 0.75 0.1 1"/>
      </body>
      <body name="rear_left_wheel" pos="-0.131 0.1878 0.0345">
        <joint name="rear_left_wheel_joint" class="wheel"/>
        <geom name="rear_left_wheel" class="wheel"/>
        <geom name="rear_left_spoke" class="visual" type="box" size="0.07 0.021 0.012"
          rgba="0.95 0.75 0.1 1"/>
      </body>
      <body name="front_right_wheel" pos="0.131 -0.1878 0.0345">
        <joint name="front_right_wheel_joint" class="wheel"/>
        <geom name="front_right_wheel" class="wheel"/>
        <geom name="front_right_spoke" class="visual" type="box" size="0.07 0.021 0.012"
          rgba="0.95 0.75 0.1 1"/>
      </body>
      <body name="rear_right_wheel" pos="-0.131 -0.1878 0.0345">
        <joint name="rear_right_wheel_joint" class="wheel"/>
        <geom name="rear_right_wheel" class="wheel"/>
        <geom name="rear_right_spoke" class="visual" type="box" size="0.07 0.021 0.012"
          rgba="0.95 0.75 0.1 1"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- Gazebo's wheels turn with their side's drive wheel: for the picture only. -->
    <joint name="front_left_wheel" joint1="front_left_wheel_joint" joint2="left_wheel_joint"/>
    <joint name="rear_left_wheel" joint1="rear_left_wheel_joint" joint2="left_wheel_joint"/>
    <joint name="front_right_wheel" joint1="front_right_wheel_joint" joint2="right_wheel_joint"/>
    <joint name="rear_right_wheel" joint1="rear_right_wheel_joint" joint2="right_wheel_joint"/>
  </equality>

  <actuator>
    <velocity name="left_wheel" class="drive" joint="left_wheel_joint"/>
    <velocity name="right_wheel" class="drive" joint="right_wheel_joint"/>
  </actuator>

  <sensor>
    <rangefinder name="ray" site="ray" cutoff="10"/>
  </sensor>
</mujoco>
