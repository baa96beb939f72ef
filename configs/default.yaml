# The default learner (every improvement on; see mjswarm/config.py and mjswarm/envs/features.py for each
# switch), chosen by the studies in configs/ablations/learner_*.yaml: MAPPO with a shared-grid critic on the
# occupancy grid pooled to 20 x 20 cells, GAE(0.95) with bootstrapping on truncation, value normalisation,
# orthogonal init, a fixed exploration variance of 0.5 (a learned log-std shrank too early: -4.0 targets),
# 4 minibatches x 5 epochs, a constant learning rate; a GRU actor (64 units over a 128-128 trunk, truncated
# BPTT over 16-step sequences) whose input adds to the LIDAR the rover's own position, last action, the time,
# the swarm's coverage memory (a cell counts as covered once a rover passes within 5 m of it) and the 4 nearest
# alive targets within 10 m; a discount of 0.90 (issue #23's recipe: results/learner_discount_detector,
# results/learner_gru_recipe). configs/feedforward.yaml is the default before that recipe.
# Environment: thesis Table 1, mixed reward, rich layouts, 7 rovers.
env:
  num_envs: 16
  num_agents: 7
  reward_type: mixed
  layout:
    mode: rich
  features:
    position: true
    last_action: true
    time: true
    coverage: true
    coverage_radius: 5.0
    nearby_targets: 4
algo:
  name: mappo
  critic: shared
  actor_hidden: [128, 128]
  actor_memory: gru
  actor_memory_size: 64
  bptt_steps: 16
  lidar_critic_hidden: [128, 128]
  shared_critic_pool: 5
  shared_critic_stem: 2
  shared_critic_channels: [16, 32]
  shared_critic_hidden: 128
  advantage: gae
  gae_lambda: 0.95
  bootstrap_truncation: true
  normalize_advantage: true
  value_norm: true
  ortho_init: true
  learn_log_std: false
  action_var: 0.5
  epochs: 5
  minibatches: 4
  actor_lr: 0.0005
  critic_lr: 0.001
  lr_anneal: false
  clip: 0.2
  max_grad_norm: 10.0
  gamma: 0.9
  batch_size: 4800
train:
  seed: 0
  device: auto
  torch_threads: 2
  total_samples: 10000000
  checkpoint_every: 20
  final_eval_episodes: 10
