<!--
  A small three-digit hand for the tests: a box palm, two fingers on its -y edge and a thumb on its +y edge,
  each a proximal and a distal capsule coupled 1:1, one velocity servo per digit. Its frame follows the
  hand interface (env/hands.py): origin at the palm centre, +x the palm normal and approach, +z up.
-->
<mujoco model="hand_three_finger">
  <default>
    <default class="tri">
      <geom contype="2" conaffinity="1" condim="3" density="1100" rgba="0.5 0.55 0.6 1"/>
      <joint type="hinge" axis="0 0 1" damping="0.2" armature="0.01" limited="true"/>
    </default>
  </default>
  <worldbody>
    <body name="tri_hand" pos="0.3 0.1 0.1" childclass="tri">
      <freejoint name="tri_free"/>
      <geom name="tri_palm" type="box" size="0.01 0.03 0.03" mass="0.25"/>
      <site name="tri_palm_centre" pos="0 0 0" size="0.004"/>
      <body name="f1_proximal" pos="0.012 -0.02 0.015">
        <joint name="f1_proximal" range="0 1.57"/>
        <geom type="capsule" fromto="0 0 0 0 -0.035 0" size="0.009"/>
        <body name="f1_distal" pos="0 -0.035 0">
          <joint name="f1_distal" range="0 1.57"/>
          <geom type="capsule" fromto="0 0 0 0 -0.035 0" size="0.008"/>
        </body>
      </body>
      <body name="f2_proximal" pos="0.012 -0.02 -0.015">
        <joint name="f2_proximal" range="0 1.57"/>
        <geom type="capsule" fromto="0 0 0 0 -0.035 0" size="0.009"/>
        <body name="f2_distal" pos="0 -0.035 0">
          <joint name="f2_distal" range="0 1.57"/>
          <geom type="capsule" fromto="0 0 0 0 -0.035 0" size="0.008"/>
        </body>
      </body>
      <body name="t_proximal" pos="0.012 0.02 0">
        <joint name="t_proximal" axis="0 0 -1" range="0 1.57"/>
        <geom type="capsule" fromto="0 0 0 0 0.035 0" size="0.009"/>
        <body name="t_distal" pos="0 0.035 0">
          <joint name="t_distal" axis="0 0 -1" range="0 1.57"/>
          <geom type="capsule" fromto="0 0 0 0 0.035 0" size="0.008"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint joint1="f1_distal" joint2="f1_proximal" polycoef="0 1 0 0 0"/>
    <joint joint1="f2_distal" joint2="f2_proximal" polycoef="0 1 0 0 0"/>
    <joint joint1="t_distal" joint2="t_proximal" polycoef="0 1 0 0 0"/>
  </equality>
  <actuator>
    <velocity name="f1_servo" joint="f1_proximal" kv="5" ctrlrange="-1 1" forcerange="-0.6 0.6"/>
    <velocity name="f2_servo" joint="f2_proximal" kv="5" ctrlrange="-1 1" forcerange="-0.6 0.6"/>
    <velocity name="t_servo" joint="t_proximal" kv="5" ctrlrange="-1 1" forcerange="-0.6 0.6"/>
  </actuator>
</mujoco>
