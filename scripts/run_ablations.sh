#!/usr/bin/env bash
# Run the committed ablation grids one after another (resumable: rerun to continue).
#   scripts/run_ablations.sh [GRID ...]      default: fidelity scalability thesis
# Extra mjswarm-ablate flags through ABLATE_FLAGS, e.g. ABLATE_FLAGS="--workers 2" or "--ray auto".
set -uo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
grids=("$@")
[ ${#grids[@]} -eq 0 ] && grids=(fidelity scalability thesis)
status=0
for g in "${grids[@]}"; do
  echo "=== $g: $(date)"
  # shellcheck disable=SC2086
  "$PY" -m mjswarm.cli.ablate "configs/ablations/$g.yaml" --resume ${ABLATE_FLAGS:-} || status=1
done
exit $status
