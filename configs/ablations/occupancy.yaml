# MAPPO trained on the mujoco backend with the critic's occupancy grid rasterised analytically or
# rendered by MuJoCo (segmentation), evaluated on both backends. The actor never sees the grid, so
# this knob acts through training only: a train-stage axis.
name: occupancy
description: >
  MAPPO (shared-grid critic, mixed reward, rich layouts) trained on mujoco with a raster or a
  rendered occupancy grid; transfer to both backends.
base: ../default.yaml
overrides:
  algo.name: mappo
  algo.critic: shared
  env.reward_type: mixed
  env.layout.mode: rich
  train.device: cpu
  train.checkpoint_every: 1000
train_backends: [mujoco]
eval_backends: [kinematic, mujoco]
seeds: [0, 1, 2]
axes:
  - name: occupancy
    stage: train
    values:
      raster: {env.occupancy: raster}
      rendered: {env.occupancy: rendered}
budgets:
  train_samples: 48000
  eval_episodes: 10
  eval_num_envs: 10
