# Towards the stronger baselines of issue #23 (item 3: >= 115 targets on unseen thesis_rich layouts within 10M
# agent-samples and 60 min a seed on 2 cores; results/learner_recipe): the default IPPO at the item's whole budget
# (10.0M) against three single changes there, 3 seeds each: wider networks (256-256 actor and critic; 64-64
# against 128-128 cost 7.2 targets in learner_ippo), the fixed exploration variance annealed from 0.5 to 0.1
# (algo.action_var_final: exploration early, a sharper policy late), and the GRU actor (the memory study's best
# arm at 5.0M). The reference arm is learner_memory's feedforward_10m, reused by digest.
#   mjswarm-ablate configs/ablations/learner_recipe.yaml --resume --workers 1 --threads 1 --reuse results/learner_memory
# Evaluation on the memory study's layouts (seed 20261221, used by nothing else); the recipe that wins is checked
# again on layouts no study has used before it becomes the default.
name: learner_recipe
description: >
  IPPO on the thesis task (7 rovers, 140 targets, rich layouts, mixed reward, 100 steps), default recipe
  (configs/feedforward_ippo.yaml) for 10.0M agent-samples, against one change each: 256-256 actor and critic (wide_10m),
  exploration variance annealed linearly from 0.5 to 0.1 over the budget (anneal_10m), a GRU actor with 64
  units and 16-step truncated BPTT (gru_10m).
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
      wide_10m: {algo.actor_hidden: [256, 256], algo.lidar_critic_hidden: [256, 256], train.total_samples: 10000000}
      anneal_10m: {algo.action_var_final: 0.1, train.total_samples: 10000000}
      gru_10m: {algo.actor_memory: gru, algo.actor_memory_size: 64, algo.bptt_steps: 16,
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
    training; a GRU policy starts each episode with zero memory. Wall times move with the host's load.
