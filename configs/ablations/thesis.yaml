# The thesis's results table re-run with the default learner (issue #10, item 5): IPPO and MAPPO x
# local, mixed, global reward x fixed, rich training layouts, plus the 3-rover global runs, 3 seeds per
# cell. Each policy is evaluated deterministically in the fixed map (layout seed 0, as the thesis's
# table) and on 100 rich layouts never used in training.
#   mjswarm-ablate configs/ablations/thesis.yaml --resume --workers 2 --threads 1
# Algorithm 1 itself at the budget it affords: configs/ablations/thesis_algorithm1.yaml.
name: thesis
description: >
  The thesis's reward x layout x algorithm grid trained with the default learner (configs/feedforward.yaml:
  LIDAR plus position, last action, time and coverage memory; GAE, fixed variance 0.5, 16 envs; MAPPO's
  critic on the pooled occupancy grid, IPPO's on the rover's own input), 3 seeds per setting.
base: ../feedforward.yaml
overrides:
  train.device: cpu
  train.checkpoint_every: 20
train_backends: [kinematic]
eval_backends: [kinematic]
seeds: [0, 1, 2]
axes:
  - name: algo
    stage: train
    values:
      ippo: {algo.name: ippo, env.occupancy_grid: false, train.total_samples: 5000000}
      mappo: {train.total_samples: 4000000}  # MAPPO's curves flatten later than IPPO's
  - name: reward
    stage: train
    values:
      global: {env.reward_type: global}
      mixed: {env.reward_type: mixed}
      local: {env.reward_type: local}
  - name: layout
    stage: train
    values:
      rich: {env.layout.mode: rich}
      fixed: {env.layout.mode: fixed}
      fixed_3rovers: {env.layout.mode: fixed, env.num_agents: 3}
  - name: map
    stage: eval
    values:
      fixed_map: {env.layout.mode: fixed}
      fresh_rich: {env.layout.mode: rich}
exclude:
  - {layout: fixed_3rovers, reward: local}
  - {layout: fixed_3rovers, reward: mixed}
# Global reward with 7 rovers still rose 1.5-3 targets per last tenth at 5.0M / 4.0M: those trainings get twice
# the budget (the 3-rover global runs had flattened and keep theirs).
amend:
  - {match: {algo: ippo, reward: global, layout: rich}, overrides: {train.total_samples: 10000000}}
  - {match: {algo: ippo, reward: global, layout: fixed}, overrides: {train.total_samples: 10000000}}
  - {match: {algo: mappo, reward: global, layout: rich}, overrides: {train.total_samples: 8000000}}
  - {match: {algo: mappo, reward: global, layout: fixed}, overrides: {train.total_samples: 8000000}}
eval_overrides:
  env.max_steps: 100
budgets:
  train_samples: 5000000
  eval_episodes: 100
  eval_num_envs: 16
  eval_seed: 20261215
  torch_threads: 1
report:
  thesis_eval: {map: fixed_map}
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
    Budget: 5.0M agent-samples per IPPO training and 4.0M per MAPPO training (~7,100 and ~5,700
    episodes of 7 rovers; the thesis trained ~1.2-2 x 10^5 episodes with Algorithm 1), except the 7-rover
    global-reward trainings: IPPO 10M and MAPPO 8M (amend), since at 5.0M / 4.0M they still rose. The
    Trainings table gives each cell's change over its last tenth; results/thesis_global_long continues the
    global-reward trainings for as many samples again. One torch thread per training, two at a time on the
    2-core machine. Algorithm 1 costs 200-354 s per iteration with the
    thesis CNN critic, so this grid runs the project's default learner instead; Algorithm 1 at the 49k
    samples it affords is results/thesis_algorithm1. The fixed map is layout seed 0 with 140 targets (the
    thesis's figures show 141); the thesis table uses it, as the thesis did. A deterministic policy in
    the fixed map repeats one episode, so its intervals come from the seeds; fresh_rich evaluates every
    policy on 100 rich layouts (evaluation seed 20261215) no training saw.
