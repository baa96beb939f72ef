# The best arm of the one-seed screen (results/learner_screen) at 3 seeds, for issue #23's stronger baselines (>= 115
# targets on unseen thesis_rich layouts within 10M agent-samples and 60 min a seed on 2 cores): a discount of 0.90
# with the coverage memory's radius at 5 m and the target detector (the 4 nearest alive targets within 10 m) scored
# 112.9 on seed 0, training 115.6 over its last tenth and still rising (+1.7), where the default's three seeds score
# 109.2-110.2 on the same layouts. The default is learner_memory's feedforward_10m and seed 0 of the arm the
# screen's cell, both reused by digest:
#   mjswarm-ablate configs/ablations/learner_discount_detector.yaml --resume --workers 1 --threads 1 \
#     --reuse results/learner_memory --reuse results/learner_screen
# Evaluation on the memory study's layouts (seed 20261221); a recipe that wins is checked again on layouts no study
# has used before it becomes the default.
name: learner_discount_detector
description: >
  IPPO on the thesis task (7 rovers, 140 targets, rich layouts, mixed reward, 100 steps), default recipe
  (configs/feedforward_ippo.yaml) for 10.0M agent-samples, against the same with discount 0.90 instead of 0.99, the coverage
  memory's radius 5 m instead of 10 and the target detector in the policy input (gamma_090_nearby_cov_r5).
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
      gamma_090_nearby_cov_r5: {algo.gamma: 0.9, env.features.coverage_radius: 5.0, env.features.nearby_targets: 4,
                                train.total_samples: 10000000}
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
