# Does global reward with 7 rovers flatten given more samples? (issue #10, item 5.) The thesis grid's global-reward
# trainings (configs/ablations/thesis.yaml: IPPO 10M, MAPPO 8M) still rose over their last tenth; here each is
# continued from its final checkpoint for as many samples again (init_from: actor, critic and value normaliser, fresh
# optimisers; the learning rate is constant, so the continuation sees the schedule an uninterrupted run would),
# and both are evaluated as the thesis grid evaluates. The `base` trainings are the thesis grid's own, reused by
# digest:
#   mjswarm-ablate configs/ablations/thesis_global_long.yaml --resume --workers 2 --threads 1 --reuse results/thesis
name: thesis_global_long
description: >
  The thesis grid's 7-rover global-reward trainings (default learner; IPPO 10M, MAPPO 8M agent-samples) continued
  for as many again, 3 seeds, rich and fixed training layouts; evaluated deterministically in the fixed map and
  on 100 fresh rich layouts.
base: ../feedforward.yaml
overrides:
  train.device: cpu
  train.checkpoint_every: 20
  env.reward_type: global
train_backends: [kinematic]
eval_backends: [kinematic]
seeds: [0, 1, 2]
axes:
  - name: algo
    stage: train
    values:
      ippo: {algo.name: ippo, env.occupancy_grid: false, train.total_samples: 10000000}
      mappo: {train.total_samples: 8000000}
  - name: budget
    stage: train
    values:
      base: {}
      twice: {}
    init_from: {twice: base}
  - name: layout
    stage: train
    values:
      rich: {env.layout.mode: rich}
      fixed: {env.layout.mode: fixed}
  - name: map
    stage: eval
    values:
      fixed_map: {env.layout.mode: fixed}
      fresh_rich: {env.layout.mode: rich}
eval_overrides:
  env.max_steps: 100
budgets:
  train_samples: 10000000
  eval_episodes: 100
  eval_num_envs: 16
  eval_seed: 20261215
  torch_threads: 1
report:
  notes: >
    Budget: the `base` rows are the thesis grid's global-reward trainings, IPPO 10M and MAPPO 8M agent-samples
    (reused by digest from results/thesis); each `twice` row continues the base policy of the same algorithm,
    seed and layout for as many samples again (IPPO 20M, MAPPO 16M in all). Its training curve and "change over the last 10%" are the continuation's own.
    One torch thread per training. Evaluation as the thesis grid: the fixed map (layout seed 0; a deterministic
    policy repeats one episode there, so its intervals come from the seeds) and 100 rich layouts of evaluation
    seed 20261215 that no training saw.
