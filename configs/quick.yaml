# The README's first run: the default learner (MAPPO, configs/default.yaml) on the thesis task
# (7 rovers, 100 x 100 map, 140 targets, rich layouts, mixed reward) for 800k agent-samples (under 3 minutes
# of training on the 2-core machine: scripts/bench_main_job.py), then a 10-episode deterministic evaluation on
# fresh layouts and RUN/trace.png.
#   mjswarm-train --config configs/quick.yaml --out runs/quick
#   mjswarm-eval runs/quick --episodes 10 --trace runs/quick/trace_eval.png
base: default.yaml
train:
  total_samples: 800000
  checkpoint_every: 20
  final_eval_episodes: 10
