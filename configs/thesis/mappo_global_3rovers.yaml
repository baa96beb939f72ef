# Thesis MAPPO, global reward, fixed layout, 3 rovers (16 envs x 100 steps x 3 = 4,800 samples).
base: base.yaml
env:
  num_envs: 16
  num_agents: 3
  reward_type: global
  layout:
    mode: fixed
algo:
  name: mappo
