#!/usr/bin/env bash
# The speed benchmarks the README quotes, each one's JSON kept with how it ran, so every number there can be
# traced to a committed file: results/benchmarks/<name>.json = {"command", "commit", "started", "host",
# "cores", "load_average_at_start", "result": <the script's JSON>}. Run it on an otherwise idle machine.
#   bash scripts/bench_all.sh [OUT_DIR] [NAME ...]      (names: env train mujoco render torchrl soak main_job;
#                                                        default all but soak, an hour, and main_job)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
out=${1:-results/benchmarks}
shift || true
names=("$@")
[ ${#names[@]} -eq 0 ] && names=(env train mujoco render torchrl)
declare -A commands=(
  [env]="taskset -c 0 .venv/bin/python scripts/bench_env.py"
  [train]=".venv/bin/python scripts/bench_train.py --iters 8"
  [mujoco]=".venv/bin/python scripts/bench_mujoco.py --repeats 3"
  [render]=".venv/bin/python scripts/bench_render.py"
  [torchrl]="taskset -c 0 .venv/bin/python scripts/bench_torchrl.py"
  [soak]=".venv/bin/python scripts/soak.py --minutes 60"
  [main_job]=".venv/bin/python scripts/bench_main_job.py"
)
WRITE='
import json, os, sys
path, command, commit, started, host, cores, load = sys.argv[1:]
record = {"command": command, "commit": commit, "started": started, "host": host, "cores": int(cores),
          "load_average_at_start": float(load), "result": json.loads(sys.stdin.read())}
with open(path + ".tmp", "w") as f:
    f.write(json.dumps(record, indent=1) + "\n")
os.replace(path + ".tmp", path)
'
mkdir -p "$out"
for name in "${names[@]}"; do
  command=${commands[$name]:-}
  if [ -z "$command" ]; then
    echo "bench_all.sh: unknown benchmark '$name'; one of: ${!commands[*]}" >&2
    exit 2
  fi
  echo "== $name: $command" >&2
  started=$(date -u +%FT%TZ)
  load=$(cut -d' ' -f1 /proc/loadavg)
  commit=$(git rev-parse HEAD)  # the code that runs: taken before, as the checkout may move on meanwhile
  result=$($command)
  # the script's JSON goes in whole, through a temporary file renamed into place (a killed run keeps the old one)
  .venv/bin/python -c "$WRITE" "$out/$name.json" "$command" "$commit" "$started" "$(hostname)" \
    "$(nproc)" "$load" <<<"$result"
  echo "   -> $out/$name.json" >&2
done
