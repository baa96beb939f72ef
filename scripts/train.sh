#!/usr/bin/env bash
# The README's main job: set up (idempotent), then a short default training run that ends with
# an evaluation and a trajectory trace. Extra arguments go to mjswarm-train.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
.venv/bin/mjswarm-train --config configs/quick.yaml --out runs/quick "$@"
