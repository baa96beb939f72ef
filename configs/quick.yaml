# The README's first run: the default learner (MAPPO, shared-grid critic) on the thesis task
# (7 rovers, 100 x 100 map, 140 targets, rich layouts, mixed reward) for 300k agent-samples.
# ~2-5 min on 2 CPU cores; ends with a 10-episode deterministic eval and RUN/trace.png.
#   mjswarm-train --config configs/quick.yaml --out runs/quick
#   mjswarm-eval runs/quick --episodes 10 --trace runs/quick/trace_eval.png
base: default.yaml
train:
  total_samples: 300000
  checkpoint_every: 10
  final_eval_episodes: 10
