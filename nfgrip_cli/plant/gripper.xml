<!--
  The two-finger gripper and its can, for nfgrip's MuJoCo plant (nfgrip_cli/plant/mujoco_plant.py).
  The placeholders ($$name) are filled in from the scenario's parameters (SI units: m, kg, s, N) by
  mujoco_plant.model_xml; every number that is not a placeholder is a documented modelling choice.

  carriage  the gripper on a vertical slide ("arm"); the plant applies the force that gives it the arm's
            acceleration (its whole subtree's mass times g + a; it is heavy, so the can's reaction on it
            hardly changes that acceleration)
  drive_l/r each finger's drive on a prismatic joint (positive = closing): the chapter's motor as an
            actuator, volts through the first-order lag tau (filterexact) to a stiff velocity servo at
            Kv volts, which the grip cannot back-drive (the worm drive)
  pad_l/r   the finger's pad, a sphere on a prismatic joint relative to its drive: a spring (the pad's
            compliance, the scenario's contact stiffness) with damping, and soft contact with the can
            (solref/solimp, elliptic friction cones, torsional friction)
  can       a free body: a cylinder of the scenario's mass and width, resting on the support (a weld to
            the carriage, switched off at lift-off) until lift-off
-->
<mujoco model="nfgrip-gripper">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="$dt" gravity="0 0 -$gravity" integrator="implicitfast" cone="elliptic"
          impratio="$impratio" solver="Newton" iterations="$iterations" tolerance="$tolerance"
          noslip_iterations="$noslip"/>
  <size memory="2M"/>
  <worldbody>
    <body name="carriage" pos="0 0 0">
      <joint name="arm" type="slide" axis="0 0 1" damping="0"/>
      <inertial pos="0 0 0.1" mass="$carriage_mass" diaginertia="0.01 0.01 0.01"/>
      <body name="drive_l" pos="-$pad_x 0 0">
        <joint name="drive_l" type="slide" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="$drive_mass" diaginertia="1e-4 1e-4 1e-4"/>
        <body name="pad_l">
          <joint name="pad_l" type="slide" axis="1 0 0" stiffness="$pad_k" damping="$pad_c"/>
          <geom name="pad_l" type="sphere" size="$pad_t" mass="$pad_mass"
                contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
          <site name="touch_l" type="sphere" size="$site_r"/>
        </body>
      </body>
      <body name="drive_r" pos="$pad_x 0 0">
        <joint name="drive_r" type="slide" axis="-1 0 0"/>
        <inertial pos="0 0 0" mass="$drive_mass" diaginertia="1e-4 1e-4 1e-4"/>
        <body name="pad_r">
          <joint name="pad_r" type="slide" axis="-1 0 0" stiffness="$pad_k" damping="$pad_c"/>
          <geom name="pad_r" type="sphere" size="$pad_t" mass="$pad_mass"
                contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
          <site name="touch_r" type="sphere" size="$site_r"/>
        </body>
      </body>
    </body>
    <body name="can" pos="0 0 0">
      <freejoint name="can"/>
      <geom name="can" type="cylinder" size="$can_r $can_h" mass="$can_mass"
            contype="0" conaffinity="0" rgba="0.8 0.1 0.1 1"/>
    </body>
  </worldbody>
  <contact>
    <pair name="grip_l" geom1="pad_l" geom2="can" condim="$condim" friction="$mu $mu $mu_torsion 0 0"
          solref="$solref" solimp="$solimp"/>
    <pair name="grip_r" geom1="pad_r" geom2="can" condim="$condim" friction="$mu $mu $mu_torsion 0 0"
          solref="$solref" solimp="$solimp"/>
  </contact>
  <equality>
    <weld name="support" body1="can" body2="carriage" solref="$solref_weld"/>
  </equality>
  <actuator>
    <general name="motor_l" joint="drive_l" dyntype="filterexact" dynprm="$tau" actearly="true"
             ctrlrange="-$v_lim $v_lim" gainprm="$servo_gain" biastype="affine" biasprm="0 0 -$servo_kv"/>
    <general name="motor_r" joint="drive_r" dyntype="filterexact" dynprm="$tau" actearly="true"
             ctrlrange="-$v_lim $v_lim" gainprm="$servo_gain" biastype="affine" biasprm="0 0 -$servo_kv"/>
  </actuator>
  <sensor>
    <touch name="force_l" site="touch_l"/>
    <touch name="force_r" site="touch_r"/>
  </sensor>
</mujoco>
