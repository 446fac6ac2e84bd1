<!--
  offroad-bench vehicle: a full-size four-wheel-drive off-road car (see docs/vehicle.md).

  Mass        2000 kg: chassis 1700 kg (centre of mass 0.5 m above the axles), wheels 4 x 75 kg
  Dimensions  wheelbase 2.90 m, track 1.65 m, wheel radius 0.40 m, body 4.6 x 1.9 x 1.85 m (l x w x h)
  Suspension  slide joint per wheel, 40 kN/m, 3 kNs/m, travel -0.14 (droop) / +0.16 m (bump);
              the spring reference puts the static ride height at joint position 0;
              anti-roll bars 30 kN/m on the left-right travel difference, front and rear
  Steering    front hinges, position servos; bicycle-equivalent limit offroad_max_steer, Ackermann
              wheel targets computed by the World (src/sim/world.cc), slew limited to offroad_steer_rate
  Drive       all-wheel drive, 1000 N m per wheel (the motors' ctrlrange), tapered to zero at
              offroad_max_speed (reverse: offroad_reverse_speed) over the top offroad_taper_fraction
  Brakes      offroad_brake_torque per wheel, a Coulomb brake (joint frictionloss written by the World)
  Contacts    wheels are spheres, the body three boxes; vehicle geoms have contype 1 / conaffinity 0
              and terrain geoms contype 0 / conaffinity 1, so the car never collides with itself
  Geom groups 2 = vehicle visuals, 3 = collision-only geoms (not drawn); the World adds the terrain
              (group 0 visual heightfield, group 3 collision heightfield) and obstacles (group 0)

  The World inserts the terrain assets before </mujoco> and the terrain and obstacle geoms before the
  last </worldbody>; this file compiles on its own too (the car then falls forever).
-->
<mujoco model="offroad_vehicle">
  <compiler angle="radian" inertiafromgeom="false"/>

  <!-- Euler integrates joint damping implicitly, which keeps the stiff suspension dampers stable at
       5 ms; RK4 would cost four model evaluations per step. Newton converges in a few iterations. -->
  <option timestep="0.005" integrator="Euler" solver="Newton" iterations="20" tolerance="1e-8"
          cone="pyramidal" jacobian="dense"/>

  <!-- Room for a car lying on its boxes (up to 50 contacts per geom pair) without reserving the
       dense njmax x njmax solver matrix of the 2.2.2 default sizes (about 80 MB per world); the
       measured stack use while driving is a few thousand numbers. -->
  <size nconmax="200" njmax="800" nstack="500000"/>

  <!-- Fixed extent so that the map znear/zfar (fractions of the extent) mean metres independent of the
       terrain size: near 0.05 m, far 500 m. -->
  <statistic extent="20" center="0 0 1"/>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <map znear="0.0025" zfar="25"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
    <quality shadowsize="2048"/>
  </visual>

  <custom>
    <numeric name="offroad_max_speed" data="15"/>
    <numeric name="offroad_reverse_speed" data="5"/>
    <numeric name="offroad_taper_fraction" data="0.3"/>
    <numeric name="offroad_brake_torque" data="1500"/>
    <numeric name="offroad_max_steer" data="0.6"/>
    <numeric name="offroad_steer_rate" data="1.5"/>
  </custom>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.95 0.95 1"
             width="256" height="256"/>
    <material name="paint" rgba="0.80 0.30 0.10 1" specular="0.5" shininess="0.5"/>
    <material name="trim" rgba="0.12 0.12 0.12 1"/>
    <material name="glass" rgba="0.15 0.25 0.35 1" specular="0.8" shininess="0.9"/>
    <material name="tyre" rgba="0.08 0.08 0.08 1"/>
    <material name="rim" rgba="0.70 0.70 0.72 1" specular="0.6"/>
    <material name="lamp" rgba="1.0 0.95 0.7 1" emission="0.5"/>
  </asset>

  <default>
    <default class="visual">
      <geom group="2" contype="0" conaffinity="0" density="0"/>
    </default>
    <default class="collision">
      <geom group="3" contype="1" conaffinity="0" friction="0.6 0.005 0.0001" rgba="0.5 0.5 0.5 0.3"/>
    </default>
    <default class="wheel">
      <!-- a sphere rolls exactly and is the cheapest shape against a heightfield -->
      <geom type="sphere" size="0.4" group="3" contype="1" conaffinity="0" friction="1.0 0.005 0.0001"
            rgba="0.5 0.5 0.5 0.3"/>
    </default>
    <default class="suspension">
      <joint type="slide" axis="0 0 1" limited="true" range="-0.14 0.16" stiffness="40000"
             springref="-0.1042" damping="3000" armature="1"/>
    </default>
    <default class="steer">
      <joint type="hinge" axis="0 0 1" limited="true" range="-0.8 0.8" damping="100" armature="0.5"/>
    </default>
    <default class="spin">
      <joint type="hinge" axis="0 1 0" damping="1" armature="0.5"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 100" dir="-0.3 -0.2 -1" diffuse="0.6 0.6 0.6"
           specular="0.1 0.1 0.1" castshadow="false"/>

    <!-- Chassis frame: origin midway between the axles at wheel-centre height, x forward, y left. -->
    <body name="chassis" pos="0 0 1">
      <freejoint name="chassis_free"/>
      <inertial pos="0 0 0.5" mass="1700" diaginertia="800 3000 3200"/>

      <geom name="chassis_floor" class="collision" type="box" size="1.05 0.75 0.2" pos="0 0 0.1"/>
      <geom name="chassis_body" class="collision" type="box" size="2.3 0.95 0.3" pos="0 0 0.55"/>
      <geom name="chassis_cabin" class="collision" type="box" size="1.25 0.85 0.3" pos="-0.35 0 1.15"/>

      <geom class="visual" type="box" size="1.05 0.75 0.2" pos="0 0 0.1" material="trim"/>
      <geom class="visual" type="box" size="2.2 0.95 0.3" pos="0 0 0.55" material="paint"/>
      <geom class="visual" type="box" size="0.08 0.97 0.14" pos="2.22 0 0.4" material="trim"/>
      <geom class="visual" type="box" size="0.08 0.97 0.14" pos="-2.22 0 0.4" material="trim"/>
      <geom class="visual" type="box" size="1.2 0.82 0.28" pos="-0.35 0 1.13" material="paint"/>
      <geom class="visual" type="box" size="1.25 0.85 0.03" pos="-0.35 0 1.42" material="paint"/>
      <geom class="visual" type="box" size="0.02 0.78 0.22" pos="0.87 0 1.12" euler="0 -0.35 0"
            material="glass"/>
      <geom class="visual" type="box" size="0.02 0.78 0.2" pos="-1.57 0 1.13" material="glass"/>
      <geom class="visual" type="box" size="1.0 0.02 0.18" pos="-0.35 0.83 1.14" material="glass"/>
      <geom class="visual" type="box" size="1.0 0.02 0.18" pos="-0.35 -0.83 1.14" material="glass"/>
      <geom class="visual" type="box" size="0.02 0.15 0.06" pos="2.31 0.7 0.7" material="lamp"/>
      <geom class="visual" type="box" size="0.02 0.15 0.06" pos="2.31 -0.7 0.7" material="lamp"/>

      <!-- front roof, looking forward and 10 degrees down -->
      <camera name="onboard" pos="0.75 0 1.5" xyaxes="0 -1 0 0.1736 0 0.9848" fovy="80"/>
      <camera name="chase" pos="-9 0 3.5" xyaxes="0 -1 0 0.2873 0 0.9578" fovy="60"/>

      <body name="wheel_fl" pos="1.45 0.825 0">
        <joint name="suspension_fl" class="suspension"/>
        <joint name="steer_fl" class="steer"/>
        <joint name="spin_fl" class="spin"/>
        <inertial pos="0 0 0" mass="75" diaginertia="2.2 3.5 2.2"/>
        <geom name="wheel_fl_collision" class="wheel"/>
        <geom class="visual" type="cylinder" size="0.4 0.14" zaxis="0 1 0" material="tyre"/>
        <geom class="visual" type="cylinder" size="0.22 0.145" zaxis="0 1 0" material="rim"/>
      </body>
      <body name="wheel_fr" pos="1.45 -0.825 0">
        <joint name="suspension_fr" class="suspension"/>
        <joint name="steer_fr" class="steer"/>
        <joint name="spin_fr" class="spin"/>
        <inertial pos="0 0 0" mass="75" diaginertia="2.2 3.5 2.2"/>
        <geom name="wheel_fr_collision" class="wheel"/>
        <geom class="visual" type="cylinder" size="0.4 0.14" zaxis="0 1 0" material="tyre"/>
        <geom class="visual" type="cylinder" size="0.22 0.145" zaxis="0 1 0" material="rim"/>
      </body>
      <body name="wheel_rl" pos="-1.45 0.825 0">
        <joint name="suspension_rl" class="suspension"/>
        <joint name="spin_rl" class="spin"/>
        <inertial pos="0 0 0" mass="75" diaginertia="2.2 3.5 2.2"/>
        <geom name="wheel_rl_collision" class="wheel"/>
        <geom class="visual" type="cylinder" size="0.4 0.14" zaxis="0 1 0" material="tyre"/>
        <geom class="visual" type="cylinder" size="0.22 0.145" zaxis="0 1 0" material="rim"/>
      </body>
      <body name="wheel_rr" pos="-1.45 -0.825 0">
        <joint name="suspension_rr" class="suspension"/>
        <joint name="spin_rr" class="spin"/>
        <inertial pos="0 0 0" mass="75" diaginertia="2.2 3.5 2.2"/>
        <geom name="wheel_rr_collision" class="wheel"/>
        <geom class="visual" type="cylinder" size="0.4 0.14" zaxis="0 1 0" material="tyre"/>
        <geom class="visual" type="cylinder" size="0.22 0.145" zaxis="0 1 0" material="rim"/>
      </body>
    </body>
  </worldbody>

  <!-- anti-roll bars: a spring on the difference of the left and right suspension travel, which
       stiffens body roll without stiffening the ride -->
  <tendon>
    <fixed name="antiroll_front" stiffness="30000">
      <joint joint="suspension_fl" coef="1"/>
      <joint joint="suspension_fr" coef="-1"/>
    </fixed>
    <fixed name="antiroll_rear" stiffness="30000">
      <joint joint="suspension_rl" coef="1"/>
      <joint joint="suspension_rr" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <position name="steer_fl_servo" joint="steer_fl" kp="4000" ctrllimited="true" ctrlrange="-0.8 0.8"/>
    <position name="steer_fr_servo" joint="steer_fr" kp="4000" ctrllimited="true" ctrlrange="-0.8 0.8"/>
    <motor name="drive_fl" joint="spin_fl" gear="1" ctrllimited="true" ctrlrange="-1000 1000"/>
    <motor name="drive_fr" joint="spin_fr" gear="1" ctrllimited="true" ctrlrange="-1000 1000"/>
    <motor name="drive_rl" joint="spin_rl" gear="1" ctrllimited="true" ctrlrange="-1000 1000"/>
    <motor name="drive_rr" joint="spin_rr" gear="1" ctrllimited="true" ctrlrange="-1000 1000"/>
  </actuator>
</mujoco>
