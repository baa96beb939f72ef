# Does the critic's occupancy grid need MuJoCo's rendering, or does the analytic raster do? MAPPO's critic sees
# the grid, its actor never does, so the grid acts through training only. The default MAPPO trained on the
# kinematic backend (4.0M agent-samples; the baselines' and the thesis grid's mixed-reward rich-layout trainings,
# reused by digest) is fine-tuned on the MuJoCo slide rover for 500k agent-samples (init_from: actor, critic and
# value normaliser) with the grid rasterised analytically or rendered by MuJoCo (segmentation through EGL),
# 3 seeds each; every policy is evaluated on both backends.
#   mjswarm-ablate configs/ablations/occupancy.yaml --resume --workers 2 --threads 1 --reuse results/thesis
name: occupancy
description: >
  Default MAPPO (shared-grid critic, mixed reward, rich layouts) trained on the kinematic backend (4.0M
  agent-samples), then fine-tuned 500k agent-samples on the MuJoCo slide rover with the critic's occupancy grid
  rasterised or rendered; each policy evaluated on both backends.
base: ../feedforward.yaml
overrides:
  train.device: cpu
train_backends: [kinematic]
eval_backends: [kinematic, mujoco]
seeds: [0, 1, 2]
axes:
  - name: occupancy
    stage: train
    values:
      kinematic: {train.total_samples: 4000000}
      raster: {env.backend: mujoco, env.occupancy: raster, train.total_samples: 500000}
      rendered: {env.backend: mujoco, env.occupancy: rendered, train.total_samples: 500000}
    init_from: {raster: kinematic, rendered: kinematic}
budgets:
  train_samples: 4000000
  eval_episodes: 20
  eval_num_envs: 10
  eval_seed: 20261215
  torch_threads: 1
report:
  notes: >
    Budget: the kinematic row trains fresh for 4.0M agent-samples (the MAPPO baselines, reused by digest from
    results/thesis); the raster and rendered rows start from the kinematic policy of the same seed and train
    500k agent-samples more on the MuJoCo slide rover (fine-tuning, fresh optimisers), the critic seeing the
    analytic raster or the rendered grid. One torch thread, two cells at a time on the 2-core machine.
    Evaluation: 20 deterministic episodes per policy and backend on rich layouts of evaluation seed 20261215,
    never used in training.
