"""Time the README's main job and score its policy; prints one JSON object.

    .venv/bin/python scripts/bench_main_job.py [--set KEY=VALUE ...]

Runs ``bash scripts/train.sh --set train.progress=false`` (set-up check, the default MAPPO for
configs/quick.yaml's budget, its 10-episode final evaluation and trace) into a fresh temporary run directory, then
scores the policy on the thesis_rich task's protocol (``mjswarm-eval RUN --task thesis_rich``: 100 episodes of
evaluation seed 20261215). ``train_wall_s`` is the training's own time (the last ``wall_s`` of metrics.csv),
``job_wall_s`` the whole command's. ``--set`` adds overrides (a smoke test runs it on a tiny budget).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mjswarm.cli.eval import main as eval_main  # noqa: E402
from mjswarm.metrics_csv import read_rows  # noqa: E402

TASK = "thesis_rich"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE", help="more overrides for mjswarm-train")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "quick"
        command = ["bash", "scripts/train.sh", "--set", "train.progress=false", *args.set, "--out", str(run)]
        t0 = time.perf_counter()
        subprocess.run(command, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
        job_wall = time.perf_counter() - t0
        last = read_rows(run / "metrics.csv")[-1]
        final = json.loads((run / "eval.json").read_text())["summary"]
        scored = run / "task.json"
        with contextlib.redirect_stdout(io.StringIO()):
            code = eval_main([str(run), "--task", TASK, "--json", str(scored)])
        if code:
            raise SystemExit(f"mjswarm-eval {run} --task {TASK} failed ({code})")
        task = json.loads(scored.read_text())["summary"]["targets_explored"]
    print(json.dumps({
        "command": " ".join(["bash", "scripts/train.sh", "--set", "train.progress=false", *args.set]),
        "iterations": int(last["iteration"]),
        "agent_samples": int(last["samples"]),
        "train_wall_s": round(float(last["wall_s"]), 1),
        "job_wall_s": round(job_wall, 1),
        "final_eval": {k: final[k] for k in ("targets_explored", "agent_collisions", "obstacle_collisions")},
        "task_protocol": {"task": TASK, "command": f"mjswarm-eval runs/quick --task {TASK}",
                          "targets_explored": round(task["mean"], 2), "ci95": round(task["ci95"], 2)},
    }, indent=1))


if __name__ == "__main__":
    main()
