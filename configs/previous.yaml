# The default learner before the learner studies of issue #10 (commit 8090b51's configs/default.yaml):
# LIDAR-only actor 64-64, annealed learning rate, 8 environments, full-grid shared critic. The study
# grids (configs/ablations/learner_*.yaml) build on it so they do not move when default.yaml does;
# scripts/bench_train.py times it beside the current default.
env:
  num_envs: 8
  num_agents: 7
  reward_type: mixed
  layout:
    mode: rich
  features:
    position: false
    last_action: false
    time: false
    coverage: false
algo:
  name: mappo
  critic: shared
  actor_hidden: [64, 64]
  lidar_critic_hidden: [64, 64]
  shared_critic_pool: 1
  shared_critic_stem: 4
  shared_critic_channels: [16, 32, 64]
  shared_critic_hidden: 256
  entropy_coef: 0.0
  advantage: gae
  gae_lambda: 0.95
  bootstrap_truncation: true
  normalize_advantage: true
  value_norm: true
  ortho_init: true
  learn_log_std: true
  action_var: 0.5
  epochs: 5
  minibatches: 4
  actor_lr: 0.0005
  critic_lr: 0.001
  lr_anneal: true
  clip: 0.2
  max_grad_norm: 10.0
  gamma: 0.99
  batch_size: 4800
train:
  seed: 0
  device: auto
  torch_threads: 2
  total_samples: 2000000
  checkpoint_every: 10
  final_eval_episodes: 10
