# One-seed screening of recipes for issue #23's stronger baselines (>= 115 targets on unseen thesis_rich layouts
# within 10M agent-samples; results/learner_screen): each arm at the full 10M budget, seed 0 only; an arm that
# beats the default's seeds (109.2-110.2 on these layouts, results/learner_recipe) by more than their spread
# goes to 3 seeds in a study of its own, which reuses this cell by digest.
#   mjswarm-ablate configs/ablations/learner_screen.yaml --resume --workers 1 --threads 1
# The coverage memory marks a cell covered once a rover passes within 10 m of its centre, whether or not the
# targets there were collected, and the miss census (results/learner_detector/miss_census.md) finds most missed
# targets passed within 10 m: coverage_r5 covers only within 5 m, so ground a rover saw but did not visit stays
# "unexplored"; nearby_cov_r5 adds the target detector (env.features.nearby_targets) to it.
# Three more arms after those (session of 2026-12-23): gamma_095 discounts at 0.95 (a 20-step horizon: a target
# reward reaches the steps that led to it, not the episode's far end); action_var_025 halves the fixed
# exploration variance (a step must end within 1 m of a target: less noise, more precise landings); gru_nearby
# gives the best arm so far (the GRU actor) the detector too. After gamma_095's screen (111.0, its training
# episodes 113.4 over the last tenth and still rising): gamma_090 discounts harder still, gru_gamma_095 gives the
# GRU actor the 0.95 discount. After gamma_090's screen (111.9, training 115.0 over the last tenth, +1.4 on the
# tenth before): gamma_085 discounts harder again, gamma_090_nearby_cov_r5 joins the three best single changes.
name: learner_screen
description: >
  IPPO on the thesis task (7 rovers, 140 targets, rich layouts, mixed reward, 100 steps), default recipe
  (configs/feedforward_ippo.yaml) for 10.0M agent-samples with one change each, seed 0: coverage memory radius 5 m instead
  of 10 (coverage_r5); the same with the target detector, the 4 nearest alive targets within 10 m
  (nearby_cov_r5); discount 0.95 instead of 0.99 (gamma_095); exploration variance 0.25 instead of 0.5
  (action_var_025); the GRU actor with the target detector (gru_nearby); discount 0.90 (gamma_090); the GRU actor
  with discount 0.95 (gru_gamma_095); discount 0.85 (gamma_085); discount 0.90 with the coverage radius 5 m and
  the target detector (gamma_090_nearby_cov_r5).
base: ../feedforward_ippo.yaml
overrides:
  train.device: cpu
  train.checkpoint_every: 20
train_backends: [kinematic]
eval_backends: [kinematic]
seeds: [0]
axes:
  - name: actor
    stage: train
    values:
      coverage_r5: {env.features.coverage_radius: 5.0, train.total_samples: 10000000}
      nearby_cov_r5: {env.features.coverage_radius: 5.0, env.features.nearby_targets: 4,
                      train.total_samples: 10000000}
      gamma_095: {algo.gamma: 0.95, train.total_samples: 10000000}
      action_var_025: {algo.action_var: 0.25, train.total_samples: 10000000}
      gamma_090: {algo.gamma: 0.9, train.total_samples: 10000000}
      gamma_085: {algo.gamma: 0.85, train.total_samples: 10000000}
      gamma_090_nearby_cov_r5: {algo.gamma: 0.9, env.features.coverage_radius: 5.0, env.features.nearby_targets: 4,
                                train.total_samples: 10000000}
      gru_nearby: {algo.actor_memory: gru, algo.actor_memory_size: 64, algo.bptt_steps: 16,
                   env.features.nearby_targets: 4, train.total_samples: 10000000}
      gru_gamma_095: {algo.actor_memory: gru, algo.actor_memory_size: 64, algo.bptt_steps: 16, algo.gamma: 0.95,
                      train.total_samples: 10000000}
budgets:
  train_samples: 5000000
  eval_episodes: 50
  eval_num_envs: 10
  eval_seed: 20261221
  torch_threads: 1
report:
  notes: >
    Budget: 10.0M agent-samples per training, one torch thread, the default IPPO otherwise; one seed per arm (a
    screen, not a result). Evaluation: 50 deterministic episodes per policy on rich layouts from evaluation seed
    20261221, never used in training.
