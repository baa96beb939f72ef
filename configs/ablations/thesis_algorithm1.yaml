# The thesis grid run with Algorithm 1 itself (issue #6, item 5), at the 49k-sample budget its cost per
# iteration affords: IPPO and MAPPO x local, mixed, global reward x fixed, rich layouts, plus the 3-rover
# global runs; 3 seeds per cell; evaluated in the fixed training map (layout seed 0: 140 targets, 100 steps).
# The same grid with the default learner at a budget where it flattens: configs/ablations/thesis.yaml.
name: thesis_algorithm1
description: >
  Algorithm 1 of the thesis (configs/thesis/base.yaml: rewards-to-go, fixed variance 0.5, Adam
  0.005, 5 full-batch epochs, whole-episode batches of 4,900 samples) for IPPO and MAPPO under the
  three rewards, fixed and rich training layouts, plus 3-rover global runs.
base: ../thesis/base.yaml
overrides:
  algo.critic: shared
  train.device: cpu
  train.checkpoint_every: 1000
train_backends: [kinematic]
eval_backends: [kinematic]
seeds: [0, 1, 2]
axes:
  - name: algo
    stage: train
    values:
      ippo: {algo.name: ippo, env.occupancy_grid: false}
      mappo: {algo.name: mappo}
  - name: reward
    stage: train
    values:
      local: {env.reward_type: local}
      mixed: {env.reward_type: mixed}
      global: {env.reward_type: global}
  - name: layout
    stage: train
    values:
      fixed: {env.layout.mode: fixed}
      rich: {env.layout.mode: rich}
      fixed_3rovers: {env.layout.mode: fixed, env.num_agents: 3, env.num_envs: 16}
exclude:
  - {layout: fixed_3rovers, reward: local}
  - {layout: fixed_3rovers, reward: mixed}
eval_overrides:
  env.layout.mode: fixed
  env.max_steps: 100
budgets:
  train_samples: 49000
  eval_episodes: 2
  eval_num_envs: 2
report:
  thesis:
    - {match: {algo: ippo, reward: local, layout: fixed}, label: "IPPO local (fixed)", targets: 115}
    - {match: {algo: mappo, reward: local, layout: fixed}, label: "MAPPO local (fixed)", targets: 97}
    - {match: {algo: ippo, reward: mixed, layout: fixed}, label: "IPPO mixed (fixed)", targets: 114}
    - {match: {algo: mappo, reward: mixed, layout: fixed}, label: "MAPPO mixed (fixed)", targets: 113}
    - {match: {algo: ippo, reward: global, layout: fixed}, label: "IPPO global (fixed)", targets: 47}
    - {match: {algo: mappo, reward: global, layout: fixed}, label: "MAPPO global (fixed)", targets: 82}
    - {match: {algo: ippo, reward: global, layout: fixed_3rovers}, label: "IPPO global, 3 rovers", targets: 107}
    - {match: {algo: mappo, reward: global, layout: fixed_3rovers}, label: "MAPPO global, 3 rovers", targets: 91}
  notes: >
    Honest budget: 49,000 agent-samples per training (10 iterations of 4,900 = 70 episodes of 7
    rovers), against ~1.2-2 x 10^5 episodes in the thesis - well under 0.1% of its training. MAPPO uses
    the project's shared-grid critic (algo.critic=shared) instead of the thesis CNN per agent-sample
    (200-354 s per iteration on this 2-core machine), everything else is Algorithm 1. The fixed map is
    layout seed 0 with 140 targets (the thesis's figures show 141). Rich-trained policies are
    evaluated in the same fixed map. A deterministic policy in a fixed map gives identical episodes,
    so the intervals come from the seeds.
