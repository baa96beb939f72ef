# The better learner (every improvement on; see mjswarm/learn/config.py for each switch):
# MAPPO with a shared-grid critic, GAE(0.95) with bootstrapping on truncation, value
# normalisation, orthogonal init, learned log-std, 4 minibatches x 5 epochs, lr annealing.
# Environment: thesis Table 1, mixed reward, rich layouts, 7 rovers.
env:
  num_envs: 8
  num_agents: 7
  reward_type: mixed
  layout:
    mode: rich
algo:
  name: mappo
  critic: shared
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
