# Sample-efficiency study of the MAPPO learner (issue #10, item 2): the proposed default against
# yesterday's default and one change at a time, 3 seeds each, on the thesis task (7 rovers,
# 140 targets, rich layouts, mixed reward, 100 steps). Every arm spells out what it changes.
#   mjswarm-ablate configs/ablations/learner_mappo.yaml --resume --workers 1
name: learner_mappo
description: >
  MAPPO on the thesis task: what the critic's view of the occupancy grid and the actor's policy
  input cost and buy. Reference arm `proposed`: the IPPO study's winning actor settings (policy
  input with own position, last action, time and coverage memory; 128-128; constant learning
  rate; fixed exploration variance 0.5; 16 environments) and a shared-grid critic on the grid
  average-pooled to 20 x 20 cells of 5 m (stem 2, channels 16-32, width 128). `full_grid_critic` gives the critic the full 100 x 100
  grid through the previous default's trunk (stem 4, channels 16-32-64, width 256). `epochs_3` runs 3 epochs
  instead of 5: 3/5 of the update's compute per agent-sample.
base: ../previous.yaml
overrides:
  algo.name: mappo
  algo.critic: shared
  env.num_envs: 16
  env.features.position: true
  env.features.last_action: true
  env.features.time: true
  env.features.coverage: true
  algo.actor_hidden: [128, 128]
  algo.lr_anneal: false
  algo.learn_log_std: false
  algo.shared_critic_pool: 5
  algo.shared_critic_stem: 2
  algo.shared_critic_channels: [16, 32]
  algo.shared_critic_hidden: 128
  train.device: cpu
  train.checkpoint_every: 1000
train_backends: [kinematic]
eval_backends: [kinematic]
seeds: [0, 1, 2]
axes:
  - name: arm
    stage: train
    values:
      proposed: {}
      full_grid_critic: {algo.shared_critic_pool: 1, algo.shared_critic_stem: 4,
                         algo.shared_critic_channels: [16, 32, 64], algo.shared_critic_hidden: 256}
      epochs_3: {algo.epochs: 3}  # less update per sample: 3/5 of the update's compute per agent-sample
budgets:
  train_samples: 1000000
  eval_episodes: 20
  eval_num_envs: 20
  eval_seed: 777
  torch_threads: 1
report:
  learner_axis: arm
  learner_threshold: 75
  notes: >
    Budget: 1,000,000 agent-samples per training cell (~1,430 episodes of 7 rovers x 100 steps).
    Evaluation: deterministic actions, 20 fresh rich layouts from evaluation seed 777; no
    evaluation layout was seen in training. Each cell trained with one torch thread, two cells at
    a time on the 2-core machine.
