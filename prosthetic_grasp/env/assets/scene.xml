<!--
  prosthetic-grasp scene: a table top and one cylinder; the hand is added from its own model file
  (env/hands.py composes a hand's file into this scene).

  Origin: written for this project. The mocap body "hand_mocap" is the human's hand pose, moved by the
  transport model; the weld "hand_carry" carries the hand's root body (its name is set by the hand's
  declaration). Units: metres, kilograms, seconds, radians.
-->
<mujoco model="prosthetic_grasp">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" solver="Newton" cone="elliptic" integrator="implicitfast" iterations="50"/>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <!-- near clipping plane 0.002 x the scene extent (about 1 mm), so the palm camera sees a close object -->
    <map znear="0.002"/>
    <quality shadowsize="1024"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.80 0.76" rgb2="0.74 0.72 0.68"
             width="512" height="512"/>
    <material name="table" texture="grid" texrepeat="8 8"/>
    <material name="object" rgba="0.85 0.35 0.20 1"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.9 0.93 0.97" rgb2="0.6 0.65 0.75"
             width="256" height="256"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.3 -0.3 1.2" dir="-0.3 0.3 -1" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <light name="fill" pos="-0.4 0.4 0.8" dir="0.4 -0.4 -0.8" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="table" type="plane" size="0.8 0.8 0.02" material="table" contype="1" conaffinity="1"/>
    <camera name="overview" pos="0.18 -0.52 0.34" xyaxes="0.985 0.170 0 -0.042 0.243 0.969" fovy="50"/>
    <camera name="top" pos="0.12 0.08 0.95" xyaxes="1 0 0 0 1 0" fovy="45"/>

    <!-- The object: radius 2.5 cm, height 25 cm, density 1000 kg/m^3 (about 0.49 kg), default friction. -->
    <body name="object" pos="0 0 0.125">
      <freejoint name="object_free"/>
      <geom name="object_geom" type="cylinder" size="0.025 0.125" density="1000" material="object"
            contype="1" conaffinity="3" condim="3"/>
      <site name="object_centre" size="0.004" rgba="1 1 0 1" group="4"/>
    </body>

    <!-- The human's hand pose: a mocap body moved by the transport model. -->
    <body name="hand_mocap" mocap="true" pos="0.3 0.1 0.1">
      <geom name="hand_mocap_marker" type="sphere" size="0.005" contype="0" conaffinity="0" rgba="0 0 1 0"
            group="5"/>
    </body>
  </worldbody>

  <equality>
    <!-- The human carries the hand: the hand base is welded to the mocap pose. -->
    <weld name="hand_carry" body1="hand_mocap" body2="hand" solref="0.01 1"/>
  </equality>
</mujoco>
