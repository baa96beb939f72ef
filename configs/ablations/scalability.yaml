# Deployment scalability (thesis Figs. 17-19): 7-rover policies run with 3 to 20 rovers,
# 70 steps, 100 targets, 10 runs per size, on both backends.
name: scalability
description: >
  7-rover policies (IPPO local rich, MAPPO mixed rich, MAPPO global rich; trained on the kinematic
  backend) deployed with 3 to 20 rovers for 70 steps among 100 targets, 10 runs per size, on both
  backends.
base: ../default.yaml
overrides:
  env.num_agents: 7
  env.layout.mode: rich
  algo.critic: shared
  train.device: cpu
  train.checkpoint_every: 1000
train_backends: [kinematic]
eval_backends: [kinematic, mujoco]
seeds: [0, 1]
axes:
  - name: policy
    stage: train
    values:
      ippo_local: {algo.name: ippo, env.reward_type: local, env.occupancy_grid: false}
      mappo_mixed: {algo.name: mappo, env.reward_type: mixed}
      mappo_global: {algo.name: mappo, env.reward_type: global}
  - name: rovers
    stage: eval
    values:
      n03: {env.num_agents: 3}
      n05: {env.num_agents: 5}
      n07: {env.num_agents: 7}
      n09: {env.num_agents: 9}
      n11: {env.num_agents: 11}
      n13: {env.num_agents: 13}
      n15: {env.num_agents: 15}
      n17: {env.num_agents: 17}
      n20: {env.num_agents: 20}
eval_overrides:
  env.max_steps: 70
  env.layout.num_targets: 100
  env.layout.mode: rich
budgets:
  train_samples: 72000
  eval_episodes: 10
  eval_num_envs: 10
report:
  scalability_axis: rovers
  notes: >
    Training budget: 72,000 agent-samples per policy (~100 episodes; the thesis trained for
    ~1.2-2 x 10^5 episodes), MAPPO with the project's shared-grid critic. Evaluation episodes use
    new rich layouts (seeds 1000..1000+r), the same for every policy and size.
