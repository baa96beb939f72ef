# Towards issue #23's stronger baselines (item 3: >= 115 targets on unseen thesis_rich layouts within 10M
# agent-samples and 60 min a seed on 2 cores; results/learner_detector). Where the default's misses lie
# (scripts/miss_census.py on the committed IPPO baseline): of the ~35 targets an episode leaves, ~6 are unreachable
# and nearly all the rest were passed within 10 m of a rover's step ends, none beyond the LIDAR's 20 m. The swarm
# sees them and does not end a step on them: its LIDAR gives the nearest target per 10 degree beam, and a step must
# end within 1 m of a target. This arm adds a target detector (env.features.nearby_targets: the 4 nearest alive
# targets within 10 m as exact (dx, dy)); the reference is learner_memory's feedforward_10m, reused by digest.
#   mjswarm-ablate configs/ablations/learner_detector.yaml --resume --workers 1 --threads 1 --reuse results/learner_memory
# Evaluation on the memory study's layouts (seed 20261221); a recipe that wins is checked again on layouts no
# study has used before it becomes the default.
name: learner_detector
description: >
  IPPO on the thesis task (7 rovers, 140 targets, rich layouts, mixed reward, 100 steps), default recipe
  (configs/feedforward_ippo.yaml) for 10.0M agent-samples, against the same with a target detector in the policy input: the
  4 nearest alive targets within 10 m of the rover as (dx, dy) / 10 m and a presence flag (nearby_targets_10m).
base: ../feedforward_ippo.yaml
overrides:
  train.device: cpu
  train.checkpoint_every: 20
train_backends: [kinematic]
eval_backends: [kinematic]
seeds: [0, 1, 2]
axes:
  - name: actor
    stage: train
    values:
      feedforward_10m: {train.total_samples: 10000000}
      nearby_targets_10m: {env.features.nearby_targets: 4, train.total_samples: 10000000}
budgets:
  train_samples: 5000000
  eval_episodes: 50
  eval_num_envs: 10
  eval_seed: 20261221
  torch_threads: 1
report:
  notes: >
    Budget: 10.0M agent-samples per training, one torch thread per cell, the default IPPO otherwise.
    Evaluation: 50 deterministic episodes per policy on rich layouts from evaluation seed 20261221, never used in
    training. Wall times move with the host's load.
