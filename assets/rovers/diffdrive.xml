<!-- The higher-fidelity rover: a free chassis on two driven wheels and two frictionless casters.
     Wheel hinges carry velocity actuators; a go-to-goal controller (mjswarm/envs/mujoco/controller.py)
     turns setpoints into wheel speeds. Only the shell touches other rovers, rocks and walls;
     wheels and casters touch the ground only (contype/conaffinity 1). -->
<mujoco model="diffdrive_rover">
  <default>
    <!-- Wheels touch the ground as spheres (one steady contact each; cylinder-plane contacts
         chatter), and look like cylinders. -->
    <default class="wheel">
      <geom type="sphere" size="0.3" mass="2" group="5" contype="1" conaffinity="1"
            condim="3" friction="1.2 0.01 0.001" rgba="0.15 0.15 0.15 0"/>
      <joint type="hinge" axis="0 1 0" damping="0.5"/>
    </default>
    <default class="tyre">
      <geom type="cylinder" size="0.3 0.08" zaxis="0 1 0" mass="0" group="5" contype="0" conaffinity="0"
            rgba="0.15 0.15 0.15 1"/>
    </default>
    <default class="caster">
      <geom type="sphere" size="0.1" mass="0.5" group="5" contype="1" conaffinity="1" condim="1"
            rgba="0.5 0.5 0.5 1"/>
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
    <velocity name="left" joint="left" kv="200" forcelimited="true" forcerange="-150 150"/>
    <velocity name="right" joint="right" kv="200" forcelimited="true" forcerange="-150 150"/>
  </actuator>
</mujoco>
