<!-- The default rover: a disc on two slide joints (x, y), driven by position actuators.
     The environment sets the shell radius, mass, gains and force limits from env.mujoco;
     the values here are what the viewer shows when this file is opened alone. -->
<mujoco model="slide_rover">
  <worldbody>
    <body name="rover" pos="0 0 0.35">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <!-- group 1 = rovers (rays, segmentation); contype/conaffinity 2 = rover shells, rocks, walls. -->
      <geom name="shell" type="cylinder" size="1.05 0.3" mass="20" group="1" contype="2" conaffinity="2"
            friction="0.3 0.005 0.0001" rgba="0.85 0.45 0.15 1"/>
      <!-- A heading-free marker on top, visual only (group 5 is never ray-cast or segmented). -->
      <geom name="cap" type="cylinder" size="0.4 0.05" pos="0 0 0.33" group="5" contype="0" conaffinity="0"
            mass="0" rgba="0.95 0.95 0.95 1"/>
      <camera name="chase" mode="track" pos="0 -8 5" xyaxes="1 0 0 0 0.53 0.85"/>
    </body>
  </worldbody>
  <actuator>
    <position name="x" joint="x" kp="2880" kv="480" forcelimited="true" forcerange="-1500 1500"/>
    <position name="y" joint="y" kp="2880" kv="480" forcelimited="true" forcerange="-1500 1500"/>
  </actuator>
</mujoco>
