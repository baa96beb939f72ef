# Sim-to-sim transfer and fidelity knobs (issue #6, items 2-3).
# IPPO, mixed reward, rich layouts, 7 rovers, trained on each backend; every policy evaluated on
# both backends. On the mujoco side one knob at a time is moved away from the default slide rover:
# toward the kinematic model (stiffer gains / more force, longer guidance period: the rover
# reaches its setpoint as the kinematic model assumes), finer timesteps than the slide rover's
# 0.01 s (0.005, 0.002), or away from it (soft gains, low force limit, short guidance period,
# differential drive, differential drive on a slippery ground (wheel friction 0.3), LIDAR noise,
# one step of action latency).
# The report ranks the knobs by how much each shrinks the sim-to-sim gap in targets explored.
name: fidelity
description: >
  Transfer matrix kinematic <-> mujoco for IPPO (mixed reward, rich layouts, 7 rovers), and one
  fidelity knob at a time on the mujoco evaluation side.
base: ../default.yaml
overrides:
  algo.name: ippo
  env.occupancy_grid: false
  env.reward_type: mixed
  env.layout.mode: rich
  train.device: cpu
  train.checkpoint_every: 1000
train_backends: [kinematic, mujoco]
eval_backends: [kinematic, mujoco]
seeds: [0, 1, 2]
axes:
  - name: knob
    stage: eval
    backends: [mujoco]
    values:
      default: {}
      stiff_gains: {env.mujoco.kp: 11520.0, env.mujoco.kv: 960.0, env.mujoco.force_limit: 6000.0}
      long_guidance: {env.mujoco.guidance_period: 1.0}
      fine_timestep: {env.mujoco.timestep: 0.002}
      timestep_5ms: {env.mujoco.timestep: 0.005}
      soft_gains: {env.mujoco.kp: 720.0, env.mujoco.kv: 240.0}
      low_force: {env.mujoco.force_limit: 200.0}
      short_guidance: {env.mujoco.guidance_period: 0.25}
      diffdrive: {env.mujoco.rover: diffdrive}
      lidar_noise: {env.lidar_noise: 0.05}
      latency1: {env.action_latency: 1}
      diffdrive_slippery: {env.mujoco.rover: diffdrive, env.mujoco.ground_friction: 0.3}
budgets:
  train_samples: 96000
  eval_episodes: 10
  eval_num_envs: 10
report:
  knob_axis: knob
  notes: >
    Budgets are tiny next to the thesis (~1.2-2 x 10^5 episodes of 700 agent-samples): 96,000
    agent-samples per training is ~140 episodes, so the policies are early-training policies; the
    gaps measure how the same weights behave under each physics, not converged performance.
