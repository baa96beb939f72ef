# The committed baselines (issue #10, items 3-4): default MAPPO (configs/default.yaml) and default
# IPPO (configs/ippo.yaml) on the thesis task - 7 rovers, 140 targets, rich layouts, mixed reward,
# 100 steps - 3 seeds each, evaluated deterministically on 100 fresh rich layouts on both backends.
#   mjswarm-ablate configs/ablations/baselines.yaml --resume --workers 1 --threads 1 --reuse results/thesis
#   .venv/bin/python scripts/export_baselines.py      # policies, manifest.json, curves
name: baselines
description: >
  Default MAPPO and default IPPO on the thesis task (7 rovers, 140 targets, rich layouts, mixed
  reward, 100 steps), 3 seeds each; every policy evaluated on 100 rich layouts never used in
  training, on the kinematic and on the MuJoCo (slide rover) backend.
base: ../default.yaml
overrides:
  train.device: cpu
  train.checkpoint_every: 20
train_backends: [kinematic]
eval_backends: [kinematic, mujoco]
seeds: [0, 1, 2]
axes:
  - name: algo
    stage: train
    values:
      ippo: {algo.name: ippo, env.occupancy_grid: false}
      mappo: {train.total_samples: 4000000}  # where its curve flattens (results/thesis); ~2x IPPO per sample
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
  train_samples: 5000000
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
