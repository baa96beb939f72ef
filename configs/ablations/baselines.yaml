# The committed baselines (issue #10, items 3-4; issue #23, item 3): MAPPO and IPPO with issue #23's recipe (the
# GRU actor, discount 0.90, the coverage memory at 5 m and the target detector; results/learner_gru_recipe) on the
# thesis task - 7 rovers, 140 targets, rich layouts, mixed reward, 100 steps - for 10M agent-samples, 3 seeds
# each, evaluated deterministically on 100 fresh rich layouts on both backends. The IPPO trainings are
# results/learner_gru_recipe's (the same cells, reused by digest):
#   mjswarm-ablate configs/ablations/baselines.yaml --resume --workers 1 --threads 1 --reuse results/learner_gru_recipe
#   .venv/bin/python scripts/export_baselines.py --check-seed 20261224   # policies, manifest.json, curves
# The recipe is spelled out over the frozen feed-forward base, so the grid's cells (and digests) do not depend on
# configs/default.yaml; a test holds each training cell equal to configs/default.yaml / configs/ippo.yaml.
name: baselines
description: >
  MAPPO and IPPO with issue #23's recipe (GRU actor, discount 0.90, coverage memory at 5 m, target detector) for
  10M agent-samples on the thesis task (7 rovers, 140 targets, rich layouts, mixed reward, 100 steps), 3 seeds
  each; every policy evaluated on 100 rich layouts never used in training, on the kinematic and on the MuJoCo
  (slide rover) backend.
base: ../feedforward.yaml
overrides:
  train.device: cpu
  train.checkpoint_every: 20
  algo.actor_memory: gru
  algo.actor_memory_size: 64
  algo.bptt_steps: 16
  algo.gamma: 0.9
  env.features.coverage_radius: 5.0
  env.features.nearby_targets: 4
train_backends: [kinematic]
eval_backends: [kinematic, mujoco]
seeds: [0, 1, 2]
axes:
  - name: algo
    stage: train
    values:
      mappo: {}
      ippo: {algo.name: ippo, env.occupancy_grid: false}
  # Deployment scalability (thesis Figs. 17-19): the 7-rover policies with 3 to 20 rovers for 70 steps
  # among 100 targets; the reference value `task` is the thesis task itself (7 rovers, 100 steps, 140).
  - name: rovers
    stage: eval
    backends: [kinematic]
    values:
      task: {}
      n03: {env.num_agents: 3, env.max_steps: 70, env.layout.num_targets: 100}
      n05: {env.num_agents: 5, env.max_steps: 70, env.layout.num_targets: 100}
      n07: {env.num_agents: 7, env.max_steps: 70, env.layout.num_targets: 100}
      n09: {env.num_agents: 9, env.max_steps: 70, env.layout.num_targets: 100}
      n11: {env.num_agents: 11, env.max_steps: 70, env.layout.num_targets: 100}
      n13: {env.num_agents: 13, env.max_steps: 70, env.layout.num_targets: 100}
      n15: {env.num_agents: 15, env.max_steps: 70, env.layout.num_targets: 100}
      n17: {env.num_agents: 17, env.max_steps: 70, env.layout.num_targets: 100}
      n20: {env.num_agents: 20, env.max_steps: 70, env.layout.num_targets: 100}
budgets:
  train_samples: 10000000
  eval_episodes: 100
  eval_num_envs: 16
  eval_seed: 20261215
  torch_threads: 1
report:
  scalability_axis: rovers
  notes: >
    Evaluation: deterministic actions (the Gaussian mean), 100 rich layouts from evaluation seed
    20261215 in batches of 16 (exactly what `mjswarm-eval POLICY --episodes 100 --seed 20261215`
    runs); training resets use seeds train.seed + 1,000,003 k and the environments' own streams,
    so no evaluation layout was seen in training. Each training ran on one torch thread, two at a
    time on the 2-core machine.
