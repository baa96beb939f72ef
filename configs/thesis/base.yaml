# Algorithm 1 of the thesis exactly (Table 1, Appendix A): every improvement switched off.
# Actor 108-64-64-2 ReLU, fixed variance 0.5, mean at deployment; MAPPO critic = Table A.2 CNN on
# a 4 x 100 x 100 tensor per agent-sample (IPPO files switch to the LIDAR critic);
# rewards-to-go, z-scored advantages, clip 0.2, 5 full-batch epochs, Adam 0.005 for both nets,
# grad norm 10, gamma 0.99, batch 4,800 (whole episodes: 7 envs x 100 steps x 7 rovers = 4,900,
# as the thesis code collects), the step limit treated as terminal.
base: ../feedforward.yaml
env:
  num_envs: 7
  num_agents: 7
  layout:
    mode: fixed
  features:  # the actor sees the 108 LIDAR values only
    position: false
    last_action: false
    time: false
    coverage: false
algo:
  name: mappo
  critic: per_agent
  actor_hidden: [64, 64]
  lidar_critic_hidden: [64, 64]
  activation: relu
  action_var: 0.5
  learn_log_std: false
  entropy_coef: 0.0
  gamma: 0.99
  advantage: rtg
  bootstrap_truncation: false
  normalize_advantage: true
  value_norm: false
  ortho_init: false
  clip: 0.2
  epochs: 5
  minibatches: 1
  actor_lr: 0.005
  critic_lr: 0.005
  lr_anneal: false
  max_grad_norm: 10.0
  batch_size: 4800
  full_episodes: true
  chunk_size: 256
train:
  total_samples: 2000000
