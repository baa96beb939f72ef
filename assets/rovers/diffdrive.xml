<!-- The higher-fidelity rover: a free chassis on two driven wheels and two frictionless casters.
     Each wheel hinge carries a velocity servo whose setpoint ramps inside MuJoCo (an integrator
     activation: ctrl is the wheel's angular acceleration), so the go-to-goal controller
     (mjswarm/envs/mujoco/controller.py) only sets ramp rates every control period and MuJoCo
     interpolates the wheel speeds between its updates. Only the shell touches other rovers,
     rocks and walls; wheels and casters touch the ground only (contype/conaffinity 1).
     The environment sets the shell radius and mass, servo gain and torque limit from env.mujoco;
     the values here are what the viewer shows when this file is opened alone. -->
<mujoco model="diffdrive_rover">
  <default>
    <!-- Wheels touch the ground as spheres (one steady contact each; cylinder-plane contacts
         chatter), and look like cylinders. The ground has contact priority, so its friction and
         solver parameters govern every wheel contact. -->
    <default class="wheel">
      <geom type="sphere" size="0.3" mass="2" group="5" contype="1" conaffinity="1"
            condim="3" friction="1.2 0.01 0.001" rgba="0.15 0.15 0.15 0"/>
      <!-- armature: the geared hub motor's rotor inertia seen at the wheel (~1e-4 kg m^2 through a
           ~100:1 gearbox). Without it the servo spins a bare 0.07 kg m^2 wheel with a ~2 ms time
           constant, a stiff mode that only a 0.002 s step resolves (MuJoCo solves contacts before the
           implicit integrator damps the servo, so at coarser steps the tyres creep); with it the
           rover converges at 0.01 s (scripts/bench_diffdrive.py measures both). -->
      <joint type="hinge" axis="0 1 0" damping="0.5" armature="1.0"/>
    </default>
    <default class="tyre">
      <geom type="cylinder" size="0.3 0.08" zaxis="0 1 0" mass="0" group="5" contype="0" conaffinity="0"
            rgba="0.15 0.15 0.15 1"/>
    </default>
    <!-- Casters are frictionless (condim 1). priority 2 outranks the ground's 1: without it the
         ground's condim 3 and friction 1 apply and a caster drags like a skid, pitching and
         bouncing the chassis. -->
    <default class="caster">
      <geom type="sphere" size="0.1" mass="0.5" group="5" contype="1" conaffinity="1" condim="1" priority="2"
            rgba="0.5 0.5 0.5 1"/>
    </default>
    <!-- Velocity servo on a ramped setpoint: act' = ctrl (rad/s^2), torque = kv (act - wheel speed).
         actearly: the torque of a step uses the activation at its end, no step of delay. -->
    <default class="drive">
      <general dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="40" biasprm="0 0 -40"
               actlimited="true" actrange="-25 25" actearly="true" forcelimited="true" forcerange="-40 40"/>
    </default>
  </default>
  <worldbody>
    <!-- The body origin is the wheel axle, 0.3 m (the wheel radius) above the ground. -->
    <body name="rover" pos="0 0 0.3">
      <freejoint name="root"/>
      <!-- Casters sit 1 cm above the ground: the weight rides on the driven wheels, and the
           chassis rocks onto a caster only when it pitches. -->
      <geom name="shell" type="cylinder" size="1.05 0.25" pos="0 0 0.15" mass="20" group="1" contype="2"
            conaffinity="2" friction="0.3 0.005 0.0001" rgba="0.15 0.45 0.85 1"/>
      <!-- A nose so heading is visible (visual only). -->
      <geom name="nose" type="box" size="0.3 0.1 0.03" pos="0.7 0 0.42" group="5" contype="0" conaffinity="0"
            mass="0" rgba="0.95 0.95 0.95 1"/>
      <geom name="caster_front" class="caster" pos="0.75 0 -0.19"/>
      <geom name="caster_back" class="caster" pos="-0.75 0 -0.19"/>
      <body name="wheel_left" pos="0 0.7 0">
        <joint name="left" class="wheel"/>
        <geom name="wheel_left" class="wheel"/>
        <geom name="tyre_left" class="tyre"/>
      </body>
      <body name="wheel_right" pos="0 -0.7 0">
        <joint name="right" class="wheel"/>
        <geom name="wheel_right" class="wheel"/>
        <geom name="tyre_right" class="tyre"/>
      </body>
      <camera name="chase" mode="track" pos="0 -8 5" xyaxes="1 0 0 0 0.53 0.85"/>
    </body>
  </worldbody>
  <actuator>
    <general name="left" joint="left" class="drive"/>
    <general name="right" joint="right" class="drive"/>
  </actuator>
</mujoco>
