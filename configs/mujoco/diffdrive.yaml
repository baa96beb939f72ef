# MuJoCo backend, higher-fidelity rover: two driven wheels, casters, friction and a go-to-goal
# controller. A 2 m move takes it ~1-1.5 s (turn, accelerate, stop), so guidance steps are longer.
base: ../default.yaml
env:
  backend: mujoco
  occupancy: rendered
  mujoco:
    rover: diffdrive
    # timestep: the rover's default (0.002 s for diffdrive; env.mujoco.timestep overrides)
    guidance_period: 1.5
    control_period: 0.02
    workers: 2
