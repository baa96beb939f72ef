# Training on physics from scratch (issue #20, item 4; results/fidelity_scratch): the default IPPO trained fresh on
# each MuJoCo rung - the slide rover, the diffdrive rover, the diffdrive rover on rough terrain - for 3.0M
# agent-samples, 3 seeds each, beside the fidelity ladder's policies (configs/ablations/fidelity.yaml: trained on
# the kinematic model for 3.0M, then fine-tuned 500k on each rung), every policy evaluated on every rung.
#   mjswarm-ablate configs/ablations/fidelity_scratch.yaml --resume --workers 2 --threads 1 --reuse results/fidelity
# The ladder's values (kinematic, slide, diffdrive, diffdrive_terrain) are fidelity.yaml's exactly, so --reuse takes
# their records by digest (their evaluations too: the eval axis and budgets are the same); only the *_scratch
# trainings and their evaluations run here. A scratch training costs ~1.5-2.5 h of one core on the diffdrive rungs:
# the grid resumes across sessions (a killed training continues from its last checkpoint).
name: fidelity_scratch
description: >
  Default IPPO (configs/feedforward_ippo.yaml: LIDAR + position, last action, time and coverage memory) trained from scratch
  on each MuJoCo rung - slide rover, diffdrive rover, diffdrive rover on terrain - for 3.0M agent-samples, beside
  the fidelity ladder's policies trained on the kinematic model (3.0M) and fine-tuned from it on each rung (500k),
  all evaluated on every rung, on 7 rovers, 140 targets, rich layouts, mixed reward, 100 guidance steps.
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
      slide_scratch: {env.backend: mujoco, env.mujoco.rover: slide, env.mujoco.guidance_period: 0.5}
      diffdrive_scratch: {env.backend: mujoco, env.mujoco.rover: diffdrive, env.mujoco.guidance_period: 1.5}
      diffdrive_terrain_scratch: {env.backend: mujoco, env.mujoco.rover: diffdrive, env.mujoco.guidance_period: 1.5,
                                  env.mujoco.world: terrain}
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
  matrix:
    rows: trained
    cols: "on"
    # does a policy trained on physics beat the kinematic one fine-tuned there (and the one never fine-tuned)?
    compare: [[slide_scratch, slide], [diffdrive_scratch, diffdrive], [diffdrive_terrain_scratch, diffdrive_terrain],
              [slide_scratch, kinematic], [diffdrive_scratch, kinematic], [diffdrive_terrain_scratch, kinematic]]
  notes: >
    Budget: the *_scratch policies train fresh on their MuJoCo rung for 3.0M agent-samples; the ladder's policies
    (reused from results/fidelity) train 3.0M on the kinematic model and, for each MuJoCo rung, 500k more there
    (fine-tuning, fresh optimisers). One torch thread per cell. Evaluation: 20 deterministic episodes per (policy,
    rung) on rich layouts from evaluation seed 20261215, never used in training; terrain follows each layout's
    seed, so every rung plays the same layouts.
