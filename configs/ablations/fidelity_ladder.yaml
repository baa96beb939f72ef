# The fidelity ladder (issue #13, item 5): the default IPPO learner trained on every rung - the kinematic
# model, MuJoCo with the slide rover, MuJoCo with the diffdrive rover, the diffdrive rover on rough
# terrain - 3 seeds each, and every policy evaluated on every rung. The report's ladder section gives the
# rung x rung matrix, each policy's transfer gap and which step up the ladder (which physical effect)
# costs the most targets.
#   mjswarm-ablate configs/ablations/fidelity_ladder.yaml --resume --workers 2 --threads 1
# Each axis value sets env.backend itself, so the grid lists one backend and the labels follow the config.
name: fidelity_ladder
description: >
  Default IPPO (configs/ippo.yaml: LIDAR + position, last action, time and coverage memory) trained on
  each rung of the fidelity ladder - kinematic, slide rover, diffdrive rover, diffdrive rover on terrain -
  and evaluated on every rung, on 7 rovers, 140 targets, rich layouts, mixed reward, 100 guidance steps.
base: ../ippo.yaml
overrides:
  train.device: cpu
  train.checkpoint_every: 20
  env.occupancy: raster  # IPPO's critic needs no grid; no rung renders
train_backends: [kinematic]
eval_backends: [kinematic]
seeds: [0, 1, 2]
axes:
  - name: trained
    stage: train
    values:
      # longest trainings first, so two workers finish together (ids and digests do not depend on order)
      diffdrive_terrain: {env.backend: mujoco, env.mujoco.rover: diffdrive, env.mujoco.guidance_period: 1.5,
                          env.mujoco.world: terrain}
      diffdrive: {env.backend: mujoco, env.mujoco.rover: diffdrive, env.mujoco.guidance_period: 1.5}
      slide: {env.backend: mujoco, env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5}
      kinematic: {}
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
    Budget: 3.0M agent-samples per training (the thesis grid's IPPO budget), one torch thread, two cells
    at a time on the 2-core machine; the MuJoCo rungs cost ~5x (slide) to ~40x (diffdrive on terrain) the
    kinematic rung per sample. Evaluation: 20 deterministic episodes per (policy, rung) on rich layouts from
    evaluation seed 20261215, never used in training; terrain follows each layout's seed, so every rung
    plays the same layouts.
