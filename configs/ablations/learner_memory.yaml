# Policies that remember (issue #23, item 2; results/learner_memory): the default IPPO's feed-forward actor
# against a GRU actor (algo.actor_memory: gru, truncated BPTT over 16-step sequences) and against the swarm's
# memory of the targets it has sensed as a policy input (env.features.target_memory), each alone and together,
# at equal agent-samples
# (5.0M, the committed baselines' budget) and at about equal wall time (the feed-forward actor for 10.0M: a GRU
# sample costs ~1.5-2x a feed-forward one on this machine, so the two have spent about the same time), 3 seeds.
#   mjswarm-ablate configs/ablations/learner_memory.yaml --resume --workers 1 --threads 1
# Evaluation on layouts from seed 20261221, used by nothing else in the project.
name: learner_memory
description: >
  IPPO on the thesis task (7 rovers, 140 targets, rich layouts, mixed reward, 100 steps), default recipe
  (configs/feedforward_ippo.yaml: LIDAR, own position, last action, time and the swarm's coverage memory), with a
  feed-forward actor or with a GRU actor whose memory runs over the episode, with or without the swarm's
  target memory (each rover reads, per egocentric sector and ring, the targets any rover has passed within
  10 m of and nobody has collected yet). Arms: feedforward (5.0M agent-samples), target_memory (5.0M), gru
  (5.0M), gru_target_memory (5.0M), feedforward_10m (10.0M: about the GRU's wall time).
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
      feedforward: {}
      target_memory: {env.features.target_memory: true}
      gru: {algo.actor_memory: gru, algo.actor_memory_size: 64, algo.bptt_steps: 16}
      gru_target_memory: {algo.actor_memory: gru, algo.actor_memory_size: 64, algo.bptt_steps: 16,
                          env.features.target_memory: true}
      feedforward_10m: {train.total_samples: 10000000}
budgets:
  train_samples: 5000000
  eval_episodes: 50
  eval_num_envs: 10
  eval_seed: 20261221
  torch_threads: 1
report:
  notes: >
    Budget: 5.0M agent-samples per training (feedforward_10m: 10.0M), one torch thread per cell, the default
    IPPO otherwise. Evaluation: 50 deterministic episodes per policy on rich layouts from evaluation seed
    20261221, never used in training or by another study; a GRU policy starts each episode with zero memory.
