# Sample-efficiency study of the IPPO learner (issue #10, item 2): the proposed default against
# yesterday's default and one change at a time, 3 seeds each, on the thesis task (7 rovers,
# 140 targets, rich layouts, mixed reward, 100 steps). Every arm spells out what it changes, so
# the grid does not move when configs/default.yaml does.
#   mjswarm-ablate configs/ablations/learner_ippo.yaml --resume --workers 2
name: learner_ippo
description: >
  IPPO on the thesis task: which settings move targets explored per agent-sample and per
  wall-second. Reference arm `proposed`: the policy input adds own position, last action, time
  and the swarm's coverage memory (env.features), 128-128 actor and critic, constant learning
  rate, 16 environments. Every other arm changes one thing; `previous` is the default before this
  study (LIDAR only, 64-64, annealed learning rate, 8 environments). `fixed_std_epochs_4` and
  `fixed_std_epochs_3` ask whether a cheaper update pays: the update's compute per agent-sample is
  proportional to the epochs, and the default (fixed_std) runs 5 (their rates come from a machine shared
  by three processes; bench_train.py times each on a quiet one).
base: ../previous.yaml
overrides:
  algo.name: ippo
  env.occupancy_grid: false
  env.num_envs: 16
  env.features.position: true
  env.features.last_action: true
  env.features.time: true
  env.features.coverage: true
  algo.actor_hidden: [128, 128]
  algo.lidar_critic_hidden: [128, 128]
  algo.lr_anneal: false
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
      previous: {env.num_envs: 8, env.features.position: false, env.features.last_action: false,
                 env.features.time: false, env.features.coverage: false, algo.actor_hidden: [64, 64],
                 algo.lidar_critic_hidden: [64, 64], algo.lr_anneal: true}
      no_coverage: {env.features.coverage: false}
      no_position_action_time: {env.features.position: false, env.features.last_action: false,
                                env.features.time: false}
      lidar_only: {env.features.position: false, env.features.last_action: false,
                   env.features.time: false, env.features.coverage: false}
      hidden_64: {algo.actor_hidden: [64, 64], algo.lidar_critic_hidden: [64, 64]}
      lr_anneal: {algo.lr_anneal: true}
      envs_64_batch_19k: {env.num_envs: 64, algo.batch_size: 19200}
      epochs_10: {algo.epochs: 10}
      entropy_001: {algo.entropy_coef: 0.01}
      gae_lambda_099: {algo.gae_lambda: 0.99}
      fixed_std: {algo.learn_log_std: false}
      # less update per sample (the default is fixed_std): epochs set the update's compute per agent-sample
      fixed_std_epochs_4: {algo.learn_log_std: false, algo.epochs: 4}
      fixed_std_epochs_3: {algo.learn_log_std: false, algo.epochs: 3}
budgets:
  train_samples: 2000000
  eval_episodes: 20
  eval_num_envs: 20
  eval_seed: 777
  torch_threads: 1
report:
  learner_axis: arm
  learner_threshold: 80
  notes: >
    Budget: 2,000,000 agent-samples per training cell (~2,860 episodes of 7 rovers x 100 steps).
    Evaluation: deterministic actions, 20 fresh rich layouts from evaluation seed 777; training
    resets use seeds train.seed + 1,000,003 k and the environments' own streams, so no evaluation
    layout was seen in training. Each cell trained with one torch thread, two cells at a time on
    the 2-core machine, so wall seconds are per core.
