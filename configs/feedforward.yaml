# The default learner of issue #10's and #23's studies until issue #23's recipe replaced it (commit 2ec1656's
# configs/default.yaml): MAPPO with a shared-grid critic, the feed-forward 128-128 actor, discount 0.99, the
# coverage memory at 10 m and no target detector. The study grids (configs/ablations/*.yaml but the baselines),
# the MuJoCo fidelity studies and the thesis configs build on it, or on feedforward_ippo.yaml, so that their
# cells (and their digests) do not move when default.yaml does.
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
algo:
  name: mappo
  critic: shared
  actor_hidden: [128, 128]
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
  gamma: 0.99
  batch_size: 4800
train:
  seed: 0
  device: auto
  torch_threads: 2
  total_samples: 5000000
  checkpoint_every: 20
  final_eval_episodes: 10
