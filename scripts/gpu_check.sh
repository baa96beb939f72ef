#!/usr/bin/env bash
# The prepared GPU check (issue #21): on a CUDA machine, in one command of at most 10 minutes, the MuJoCo Warp
# backend's guidance steps/s at E = 256 / 1,024 / 4,096 / 8,192 and the default learner's agent-samples/s on it,
# into results/benchmarks/gpu.json (rewritten after each measurement, so a cut-short run keeps what it measured).
#   bash scripts/gpu_check.sh            # extra arguments go to scripts/bench_warp.py
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
source scripts/setup.sh
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv || echo "nvidia-smi: not available"
timeout 540 .venv/bin/python scripts/bench_warp.py --sizes 256 1024 4096 8192 --steps 5 --learner-samples 200000 \
  --device cuda "$@"
