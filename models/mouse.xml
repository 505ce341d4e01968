<!--
  A UKMARSbot-class classic micromouse: two driven wheels on N20 6 V 20:1
  gearmotors with magnetic encoders, two nylon skids, time-of-flight sensors
  (VL53L0X ahead, VL6180X to the sides and, optionally, on the front
  diagonals). SI units: metres, kilograms, seconds, radians.
  Sources of every number: README.md beside this file.

  Frame: origin at the middle of the wheel axle, x forward, y left, z up.
-->
<mujoco model="mouse">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="mouse">
      <joint damping="0" armature="0"/>
      <geom contype="1" conaffinity="1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0" density="0"/>
      </default>
      <default class="collision">
        <geom group="3" mass="0" density="0"/>
        <default class="wheel">
          <!-- The tyre meets the floor at one point under the axle, as a crowned tyre does:
               a sphere that touches only the floor (contype 1). A cylinder's two edge contacts
               would scrub against every turn. Silicone on painted wood: friction 1 to 2.
               solref 4 ms: a stiff contact, so that the tyre sinks 0.02 mm, not 0.2 mm,
               and the rolling radius stays the wheel's. -->
          <geom type="sphere" size="0.016" friction="1.5 0.005 0.0001" condim="3"
                contype="1" conaffinity="1" solref="0.004 1"/>
        </default>
        <default class="bumper">
          <!-- what of the mouse can touch a wall (contype 2): chassis and wheel rims -->
          <geom contype="2" conaffinity="2"/>
        </default>
        <default class="skid">
          <!-- polished nylon skid on painted wood -->
          <geom type="sphere" size="0.004" friction="0.15 0.005 0.0001" condim="3"/>
        </default>
      </default>
      <default class="wheel_joint">
        <!-- armature: N20 rotor inertia reflected through the 20:1 gearbox (20^2 x 1e-8);
             frictionloss: the gearbox's no-load drag, giving the real PWM dead band -->
        <joint type="hinge" axis="0 1 0" armature="4e-6" damping="2e-6" frictionloss="6e-4"/>
      </default>
      <default class="tof">
        <site type="box" size="0.002 0.004 0.001" rgba="0.9 0.2 0.2 1" group="4"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="pcb" rgba="0.05 0.35 0.15 1"/>
    <material name="tyre" rgba="0.1 0.1 0.1 1"/>
    <material name="hub" rgba="0.85 0.85 0.85 1"/>
    <material name="motor" rgba="0.7 0.7 0.75 1"/>
    <material name="battery" rgba="0.15 0.2 0.6 1"/>
  </asset>

  <worldbody>
    <body name="mouse" childclass="mouse" pos="0 0 0.016">
      <freejoint name="mouse_root"/>
      <!-- 104 g for PCB, battery, motors and electronics; the wheels add 2 x 4 g -->
      <inertial pos="0.005 0 0.004" mass="0.104" diaginertia="3.5e-5 8.3e-5 1.11e-4"/>
      <!-- contype 3: the chassis also meets the floor, should the mouse ever tip -->
      <geom name="chassis_collision" class="bumper" type="box" size="0.048 0.030 0.006"
            pos="0.012 0 0.008" contype="3"/>
      <geom name="front_skid" class="skid" pos="0.045 0 -0.0115"/>
      <geom name="rear_skid" class="skid" pos="-0.028 0 -0.0115"/>
      <geom name="pcb" class="visual" type="box" size="0.048 0.030 0.0008" pos="0.012 0 0.004"
            material="pcb"/>
      <geom name="battery" class="visual" type="box" size="0.018 0.017 0.006" pos="-0.012 0 0.011"
            material="battery"/>
      <geom name="motor_left" class="visual" type="cylinder" size="0.006 0.012"
            pos="0 0.019 0" euler="1.5708 0 0" material="motor"/>
      <geom name="motor_right" class="visual" type="cylinder" size="0.006 0.012"
            pos="0 -0.019 0" euler="1.5708 0 0" material="motor"/>
      <!-- ToF sensors: each ray is the site's +z axis; all clear the wheels -->
      <site name="tof_front" class="tof" pos="0.060 0 0.012" zaxis="1 0 0"/>
      <site name="tof_left" class="tof" pos="0.034 0.028 0.012" zaxis="0 1 0"/>
      <site name="tof_right" class="tof" pos="0.034 -0.028 0.012" zaxis="0 -1 0"/>
      <site name="tof_front_left" class="tof" pos="0.052 0.020 0.012" zaxis="1 1 0"/>
      <site name="tof_front_right" class="tof" pos="0.052 -0.020 0.012" zaxis="1 -1 0"/>
      <site name="imu" pos="0 0 0.006" size="0.002" group="4"/>
      <body name="wheel_left" pos="0 0.037 0">
        <joint name="wheel_left" class="wheel_joint"/>
        <inertial pos="0 0 0" mass="0.004" diaginertia="5.3e-7 5.3e-7 5.1e-7"/>
        <geom name="wheel_left_tyre" class="wheel"/>
        <geom name="wheel_left_rim" class="bumper" type="cylinder" size="0.016 0.004"
              euler="1.5708 0 0"/>
        <geom name="wheel_left_visual" class="visual" type="cylinder" size="0.016 0.004"
              euler="1.5708 0 0" material="tyre"/>
        <geom name="wheel_left_hub" class="visual" type="box" size="0.012 0.0045 0.002"
              material="hub"/>
      </body>
      <body name="wheel_right" pos="0 -0.037 0">
        <joint name="wheel_right" class="wheel_joint"/>
        <inertial pos="0 0 0" mass="0.004" diaginertia="5.3e-7 5.3e-7 5.1e-7"/>
        <geom name="wheel_right_tyre" class="wheel"/>
        <geom name="wheel_right_rim" class="bumper" type="cylinder" size="0.016 0.004"
              euler="1.5708 0 0"/>
        <geom name="wheel_right_visual" class="visual" type="cylinder" size="0.016 0.004"
              euler="1.5708 0 0" material="tyre"/>
        <geom name="wheel_right_hub" class="visual" type="box" size="0.012 0.0045 0.002"
              material="hub"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- N20 6 V 20:1: K = 6 V / 1676 rad/s (16 000 rpm motor shaft, no load), R so that the
         stall torque at the gearbox output is 0.0167 N m at 6 V. ctrl is the motor voltage. -->
    <dcmotor name="motor_left" joint="wheel_left" motorconst="0.00358" resistance="25.7" gear="20"
             ctrlrange="-12 12"/>
    <dcmotor name="motor_right" joint="wheel_right" motorconst="0.00358" resistance="25.7" gear="20"
             ctrlrange="-12 12"/>
  </actuator>

  <sensor>
    <jointpos name="encoder_left" joint="wheel_left"/>
    <jointpos name="encoder_right" joint="wheel_right"/>
    <jointvel name="wheel_speed_left" joint="wheel_left"/>
    <jointvel name="wheel_speed_right" joint="wheel_right"/>
    <rangefinder name="tof_front" site="tof_front"/>
    <rangefinder name="tof_left" site="tof_left"/>
    <rangefinder name="tof_right" site="tof_right"/>
    <rangefinder name="tof_front_left" site="tof_front_left"/>
    <rangefinder name="tof_front_right" site="tof_front_right"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0.016 1 0 0 0 0 0"/>
  </keyframe>
</mujoco>
