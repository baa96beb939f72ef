#!/usr/bin/env bash
# The trajectory videos and time strips the documentation shows (results/media/), rendered through EGL from a
# committed baseline policy on the score table's own evaluation episodes (each task's held-out seed).
#   bash scripts/render_media.sh            # ~1 min on one core
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
policy=results/baselines/policies/thesis_rich_mappo_s0.pt
out=${MEDIA_OUT:-results/media}  # MEDIA_OUT: another folder (the tests)
mkdir -p "$out"
export OMP_NUM_THREADS=1 MJSWARM_TORCH_THREADS=1
# the kinematic model the policy trained on, replayed in the MuJoCo scene
.venv/bin/mjswarm-render "$policy" --task thesis_rich --camera top --size 480 \
  --out "$out/thesis_rich_kinematic.mp4" --strip "$out/thesis_rich_kinematic_strip.png"
# the same policy, zero-shot, on the differential-drive rover over rough terrain
.venv/bin/mjswarm-render "$policy" --task thesis_rich_mujoco_terrain --camera orbit --size 480 \
  --out "$out/thesis_rich_mujoco_terrain.mp4" --strip "$out/thesis_rich_mujoco_terrain_strip.png"
