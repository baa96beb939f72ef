# MuJoCo backend, higher-fidelity rover: two driven wheels, casters, friction and a go-to-goal
# controller. A 2 m move takes it ~1-1.5 s (turn, accelerate, stop), so guidance steps are longer.
base: ../default.yaml
env:
  backend: mujoco
  occupancy: rendered
  mujoco:
    rover: diffdrive
    # timestep: the rover's default (0.01 s for diffdrive; env.mujoco.timestep overrides);
    # control_period: the default 0.1 s (MuJoCo ramps the wheel speeds in between)
    guidance_period: 1.5
    workers: 2
