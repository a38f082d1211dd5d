<mujoco model="crossing">
  <!--
    A corridor 4 m wide that two people cross, a cart rolling back and forth and a
    post on a smooth loop: one of each kind of mover (docs/worlds.md, "Moving worlds").
  -->
  <worldbody>
    <geom name="floor" type="plane" size="12 12 0.05"/>
    <site name="start" type="box" size="0.1 0.05 0.01" pos="-6 0 0"/>
    <site name="goal" type="sphere" size="0.15" pos="6 0 0" group="5"/>
    <geom name="wall_north" type="box" pos="0 2.1 0.25" size="8 0.1 0.25" rgba="0.75 0.45 0.25 1"/>
    <geom name="wall_south" type="box" pos="0 -2.1 0.25" size="8 0.1 0.25" rgba="0.75 0.45 0.25 1"/>
    <body name="person_0" mocap="true" pos="-1 1.5 0.86">
      <geom type="capsule" size="0.25 0.6" rgba="0.95 0.75 0.3 1"/>
    </body>
    <body name="person_1" mocap="true" pos="2 -1.5 0.86">
      <geom type="capsule" size="0.25 0.6" rgba="0.95 0.75 0.3 1"/>
    </body>
    <body name="cart" mocap="true" pos="4 -1.2 0.41">
      <geom type="box" size="0.4 0.3 0.4" rgba="0.3 0.6 0.3 1"/>
    </body>
    <body name="post" mocap="true" pos="0 0 0.51">
      <geom type="cylinder" size="0.3 0.5" rgba="0.85 0.2 0.2 1"/>
    </body>
  </worldbody>
  <custom>
    <text name="apf_mj:mover:person_0" data="motion=person speeds=1.0 mode=bounce points=-1,-1.5;-1,1.5"/>
    <text name="apf_mj:mover:person_1" data="motion=person speeds=1.3 mode=bounce points=2,1.5;2,-1.5"/>
    <text name="apf_mj:mover:cart" data="motion=path speeds=0.6 mode=bounce points=4,-1.2;4,1.2"/>
    <text name="apf_mj:mover:post" data="motion=curve speeds=0.8,0.5,0.8,0.5 points=0,0;-2,1;-3,0;-2,-1"/>
  </custom>
</mujoco>
