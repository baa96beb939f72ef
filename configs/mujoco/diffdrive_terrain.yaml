# The terrain rung, higher-fidelity rover: the diffdrive rover tilts and slips on each layout's seeded
# heightfield (env.mujoco.terrain). Everything else: mujoco/diffdrive.
base: diffdrive.yaml
env:
  mujoco:
    world: terrain
