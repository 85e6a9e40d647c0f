<!--
  Two-link planar arm of Vanualailai & Sharma, "Moving a Robot Arm", for MuJoCo >= 4.0.1.

  Units: metres, kilograms, seconds, radians, newton metres.
  Plane of motion: xy (z = 0). Both hinges turn about +z, angles anticlockwise as in the
  paper: theta1 (joint `shoulder`) of link 1 from the x axis, theta2 (joint `elbow`) of
  link 2 relative to link 1. Gravity acts in the plane, along -y; `sim` builds a scene from
  this file and a scenario (walls, target, initial state) and can switch gravity off.

  Geometry (lengths l1 = l2 = 3 are the paper's; the scenario files must agree):
  - shoulder housing: a static cylinder of radius 0.5 around the shoulder axis. The
    shoulder sits at the rectangle's corner (0, 0), so a link of any thickness would touch
    the floor and the left wall at its root whatever the angles; the housing is the motor
    mount in that corner, and link 1's geometry starts at 0.6 from the axis, beyond it.
  - link 1: capsule of radius 0.02 from 0.6 to 3 along its axis; link 2: capsule of radius
    0.02 from the elbow to the end-effector. Visual geoms (group 2) have the same shapes as
    the collision geoms (group 3), so what a render shows is what collides.
  - backdrop: a checkered plane at z = -0.3, behind the plane of motion and the walls
    (which reach z = -0.2), visual only (group 2, no contact, no mass): what a top view
    looks down at, so that a frame is never a black void. The skybox shows past its edge
    in a perspective view.
  - collision filtering: arm geoms (contype 1, conaffinity 2) collide only with obstacle
    geoms (contype 2, conaffinity 1), never with each other; link 1 is a child of the
    housing's body, so parent filtering keeps it from colliding with its own mount.

  Inertia: each link is a uniform 1 kg rod of its full length l along its x axis,
  centre of mass at l/2, Izz = Iyy = m l^2 / 12 = 0.75 kg m^2, Ixx = m r^2 / 2 = 2e-4.
  Only Izz matters for motion in the plane.

  Actuators: one unlimited torque motor per joint, gear 1, named after the joint; the
  controller's torques come from inverse dynamics (mj_inverse).
-->
<mujoco model="two_link_arm">
  <compiler angle="radian" autolimits="true"/>

  <!-- Semi-implicit Euler at 1 ms: the scheme the comparison of `sim compare` analyses. -->
  <option timestep="0.001" integrator="Euler" gravity="0 -9.81 0"/>

  <visual>
    <global offwidth="1920" offheight="1080"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.25 0.25 0.25" specular="0 0 0"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.68 0.82"
             rgb2="0.08 0.1 0.14" width="512" height="3072"/>
    <texture name="checker" type="2d" builtin="checker" rgb1="0.84 0.85 0.87"
             rgb2="0.78 0.8 0.82" mark="edge" markrgb="0.7 0.72 0.76" width="300"
             height="300"/>
    <!-- 0.5 m squares: a scale bar in every frame. -->
    <material name="backdrop" texture="checker" texrepeat="24 24" reflectance="0"/>
    <material name="link" rgba="0.12 0.3 0.75 1" specular="0.3" shininess="0.5"/>
    <material name="housing" rgba="0.35 0.36 0.4 1" specular="0.2"/>
    <material name="joint" rgba="0.1 0.1 0.14 1"/>
    <material name="wall" rgba="0.72 0.6 0.45 1" specular="0.1"/>
  </asset>

  <default>
    <default class="arm">
      <joint type="hinge" axis="0 0 1" damping="0" armature="0"/>
      <motor gear="1"/>
      <site size="0.04" group="1"/>
      <default class="visual">
        <geom type="capsule" size="0.02" contype="0" conaffinity="0" group="2" mass="0"
              material="link"/>
      </default>
      <default class="collision">
        <geom type="capsule" size="0.02" contype="1" conaffinity="2" group="3" mass="0"/>
      </default>
    </default>
    <default class="obstacle">
      <geom contype="2" conaffinity="1" group="3" mass="0"/>
    </default>
  </default>

  <worldbody>
    <!-- From above and a little to the left and below, so that a wall's sides and top
         are lit differently in a perspective view. -->
    <light name="top" pos="-2 -1 10" dir="0.2 0.1 -1" directional="true" diffuse="0.55 0.55 0.55"
           specular="0.1 0.1 0.1" castshadow="false"/>
    <geom name="backdrop" type="plane" size="12 12 0.1" pos="1.5 2.5 -0.3" material="backdrop"
          contype="0" conaffinity="0" group="2"/>
    <site name="target" type="sphere" size="0.06" rgba="0.1 0.75 0.2 1" pos="2.2 5.2 0"
          group="1"/>
    <body name="base" pos="0 0 0">
      <geom name="shoulder_housing" class="obstacle" type="cylinder" size="0.5 0.05"
            material="housing" group="2"/>
      <body name="upper_arm" childclass="arm">
        <joint name="shoulder"/>
        <inertial pos="1.5 0 0" mass="1" diaginertia="0.0002 0.75 0.75"/>
        <geom name="link1_visual" class="visual" fromto="0.6 0 0 3 0 0"/>
        <geom name="link1" class="collision" fromto="0.6 0 0 3 0 0"/>
        <body name="forearm" pos="3 0 0">
          <joint name="elbow"/>
          <inertial pos="1.5 0 0" mass="1" diaginertia="0.0002 0.75 0.75"/>
          <geom name="elbow_visual" class="visual" type="cylinder" size="0.05 0.03"
                material="joint"/>
          <geom name="link2_visual" class="visual" fromto="0 0 0 3 0 0"/>
          <geom name="link2" class="collision" fromto="0 0 0 3 0 0"/>
          <site name="end_effector" pos="3 0 0" rgba="0.9 0.6 0.1 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder" class="arm" joint="shoulder"/>
    <motor name="elbow" class="arm" joint="elbow"/>
  </actuator>

  <!-- Table V's initial angles: theta1 = 7 pi / 18, theta2 = -2 pi / 3. -->
  <keyframe>
    <key name="home" qpos="1.2217304763960306 -2.0943951023931953"/>
  </keyframe>
</mujoco>
