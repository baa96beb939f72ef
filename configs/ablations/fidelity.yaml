# The fidelity ladder (issue #13, item 5; results/fidelity): the default IPPO learner trained on the kinematic
# model (3.0M agent-samples, fresh), then fine-tuned from that policy on each MuJoCo rung - the slide rover, the diffdrive
# rover, the diffdrive rover on rough terrain - for 500k agent-samples (init_from), 3 seeds each; every policy
# evaluated on every rung. The report's ladder section gives the rung x rung matrix, each policy's transfer gap
# and which step up the ladder (which physical effect) costs the most targets.
#   mjswarm-ablate configs/ablations/fidelity.yaml --resume --workers 2 --threads 1
# Why fine-tuning: training on the diffdrive rover (a guidance step is 1.5 s of 0.01 s physics for 7 rovers) costs
# ~20x the kinematic model per agent-sample (this grid's report: 500k in ~15 min flat, ~22 min on terrain), so
# 3.0M fresh samples there would take ~1.5-2.2 h a seed on one core. Fine-tuning the kinematic
# policy is what a robotics team does with a cheap simulator: the matrix then shows both what the kinematic
# policy loses zero-shot on each rung and what training on that rung wins back.
# Each axis value sets env.backend itself, so the grid lists one backend and the labels follow the config.
name: fidelity
description: >
  Default IPPO (configs/feedforward_ippo.yaml: LIDAR + position, last action, time and coverage memory) trained on the
  kinematic rung (3.0M agent-samples) and fine-tuned from it on each MuJoCo rung - slide rover, diffdrive
  rover, diffdrive rover on terrain - (500k agent-samples), then evaluated on every rung, on 7 rovers, 140
  targets, rich layouts, mixed reward, 100 guidance steps.
base: ../feedforward_ippo.yaml
overrides:
  train.device: cpu
  train.checkpoint_every: 10
  env.occupancy: raster  # IPPO's critic needs no grid; no rung renders
train_backends: [kinematic]
eval_backends: [kinematic]
seeds: [0, 1, 2]
axes:
  - name: trained
    stage: train
    values:
      kinematic: {}
      slide: {env.backend: mujoco, env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5,
              train.total_samples: 500000}
      diffdrive: {env.backend: mujoco, env.mujoco.rover: diffdrive, env.mujoco.guidance_period: 1.5,
                  train.total_samples: 500000}
      diffdrive_terrain: {env.backend: mujoco, env.mujoco.rover: diffdrive, env.mujoco.guidance_period: 1.5,
                          env.mujoco.world: terrain, train.total_samples: 500000}
    init_from: {slide: kinematic, diffdrive: kinematic, diffdrive_terrain: kinematic}
  - name: "on"
    stage: eval
    values:
      kinematic: {env.backend: kinematic}
      slide: {env.backend: mujoco, env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5,
              env.mujoco.world: flat}
      diffdrive: {env.backend: mujoco, env.mujoco.rover: diffdrive, env.mujoco.guidance_period: 1.5,
                  env.mujoco.world: flat}
      diffdrive_terrain: {env.backend: mujoco, env.mujoco.rover: diffdrive, env.mujoco.guidance_period: 1.5,
                          env.mujoco.world: terrain}
budgets:
  train_samples: 3000000
  eval_episodes: 20
  eval_num_envs: 10
  eval_seed: 20261215
  torch_threads: 1
report:
  matrix: {rows: trained, cols: "on"}
  notes: >
    Budget: the kinematic policies train fresh for 3.0M agent-samples (the thesis grid's IPPO budget when this
    grid ran; it is 5.0M now); each
    MuJoCo rung's policies start from the kinematic policy of the same seed and train 500k agent-samples more
    on that rung (fine-tuning, fresh optimisers), so a rung's row is "kinematic, then this rung". One torch
    thread, two cells at a time on the 2-core machine. Evaluation: 20 deterministic episodes per (policy, rung)
    on rich layouts from evaluation seed 20261215, never used in training; terrain follows each layout's seed,
    so every rung plays the same layouts.
