# Deployment scalability (thesis Figs. 17-19): the thesis's three 7-rover policy families (IPPO local,
# MAPPO mixed, MAPPO global, trained on rich layouts with the default learner) run with 3 to 20 rovers,
# 70 steps, 100 targets, 10 runs per size, on both backends. The trainings are exactly those of
# configs/ablations/thesis.yaml (same resolved configs and budgets), so the grid evaluates its policies:
#   mjswarm-ablate configs/ablations/scalability.yaml --resume --workers 1 --threads 1 --reuse results/thesis \
#     --reuse results/thesis_global_long
name: scalability
description: >
  7-rover policies (IPPO local rich, MAPPO mixed rich, MAPPO global rich; the default learner, trained on
  the kinematic backend, 3 seeds) deployed with 3 to 20 rovers for 70 steps among 100 targets, 10 runs
  per size, on both backends.
base: ../feedforward.yaml
overrides:
  train.device: cpu
  train.checkpoint_every: 20
train_backends: [kinematic]
eval_backends: [kinematic, mujoco]
seeds: [0, 1, 2]
axes:
  - name: policy
    stage: train
    values:
      ippo_local: {algo.name: ippo, env.occupancy_grid: false, env.reward_type: local, env.layout.mode: rich,
                   train.total_samples: 5000000}
      mappo_mixed: {env.reward_type: mixed, env.layout.mode: rich, train.total_samples: 4000000}
      mappo_global: {env.reward_type: global, env.layout.mode: rich, train.total_samples: 8000000}
      # the same trainings continued for 8M more (results/thesis_global_long, reused by digest)
      mappo_global_16M: {env.reward_type: global, env.layout.mode: rich, train.total_samples: 8000000}
    init_from: {mappo_global_16M: mappo_global}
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
  train_samples: 5000000
  eval_episodes: 10
  eval_num_envs: 10
  eval_seed: 20261215
  torch_threads: 1
report:
  scalability_axis: rovers
  notes: >
    Training: the default learner (configs/feedforward.yaml), 5.0M agent-samples for IPPO, 4.0M for MAPPO mixed
    and 8.0M for MAPPO global (its curves rose longer), taken from results/thesis (`--reuse`; the trainings'
    configs and digests are identical), and MAPPO global continued to 16M (results/thesis_global_long). Evaluation: deterministic actions on 10 rich layouts per size from
    evaluation seed 20261215 (never used in training), the same layouts for every policy at one size.
