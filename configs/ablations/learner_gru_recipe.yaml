# The discount-and-detector recipe (results/learner_discount_detector: 112.5 [110.6, 114.1] on these layouts, 3
# seeds, training 114.8 and flat) with the GRU actor, the best single change of results/learner_recipe (+1.5 over
# the feed-forward default at 10M): issue #23's stronger baselines aim at >= 115 targets on unseen thesis_rich
# layouts within 10M agent-samples and 60 min a seed on 2 cores, and the feed-forward recipe takes ~18 min a seed,
# so a GRU sample's double cost fits. The feed-forward recipe's cells are reused by digest:
#   mjswarm-ablate configs/ablations/learner_gru_recipe.yaml --resume --workers 1 --threads 1 \
#     --reuse results/learner_discount_detector
name: learner_gru_recipe
description: >
  IPPO on the thesis task (7 rovers, 140 targets, rich layouts, mixed reward, 100 steps) for 10.0M agent-samples
  with discount 0.90, the coverage memory's radius 5 m and the target detector (the 4 nearest alive targets within
  10 m): the feed-forward 128-128 actor (gamma_090_nearby_cov_r5) against a GRU actor (64 units, 16-step
  truncated BPTT) with the same input (gru_gamma_090_nearby_cov_r5).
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
      gamma_090_nearby_cov_r5: {algo.gamma: 0.9, env.features.coverage_radius: 5.0, env.features.nearby_targets: 4,
                                train.total_samples: 10000000}
      gru_gamma_090_nearby_cov_r5: {algo.actor_memory: gru, algo.actor_memory_size: 64, algo.bptt_steps: 16,
                                    algo.gamma: 0.9, env.features.coverage_radius: 5.0,
                                    env.features.nearby_targets: 4, train.total_samples: 10000000}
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
