# MuJoCo backend, default rover: slide joints + position servos, rendered occupancy.
# Everything else (learner, budget, env counts) comes from the default config.
base: ../default.yaml
env:
  backend: mujoco
  occupancy: rendered
  mujoco:
    rover: slide
    # timestep: the rover's default (0.01 s for slide; env.mujoco.timestep overrides)
    guidance_period: 0.5
    workers: 2
