"""Soak: train on the MuJoCo slide rover with rollout workers for an hour and watch every process; prints JSON.

A real ``mjswarm-train`` run (``mjswarm.learn.trainer.train``: rendered occupancy, checkpoints, metrics.csv,
TensorBoard) of the default MAPPO on configs/mujoco/slide.yaml with env.workers=2 (the parent steps shard 0,
one worker process shard 1), stopped after --minutes by its own SIGTERM (the graceful preemption path, so the
run ends with a checkpoint like a preempted job). Every --sample-every seconds, after an iteration, it records
for the trainer and each worker: resident memory (VmRSS), open file descriptors, threads, and the GL contexts
of the occupancy renderer open in it. ``summary`` per process: RSS at the end of --warmup-minutes and at the end,
and the growth after warm-up as percent per hour (least-squares slope of RSS over the post-warm-up samples,
divided by the RSS at warm-up); ``ok`` says whether every process grew less than 5% per hour and kept its fds
and GL contexts.

    .venv/bin/python scripts/soak.py [--minutes 60] [--warmup-minutes 10] [--sample-every 30] [--set k=v ...]
    bash scripts/bench_all.sh results/benchmarks soak     (the same, kept with its command, commit and load)
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from mjswarm.config import load_config
from mjswarm.learn.preemption import Preempted
from mjswarm.learn.trainer import train

GROWTH_LIMIT = 5.0
"""Percent per hour of RSS growth after warm-up that the soak accepts (issue #24)."""


def process_sample(pid: int) -> dict[str, float]:
    """RSS (MiB), open fds and threads of ``pid`` from /proc."""
    status = dict(line.split(":", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines() if ":" in line)
    return {"rss_mib": int(status["VmRSS"].split()[0]) / 1024, "fds": len(os.listdir(f"/proc/{pid}/fd")),
            "threads": int(status["Threads"])}


def growth_percent_per_hour(t: np.ndarray, rss: np.ndarray) -> float:
    """Least-squares slope of ``rss`` over ``t`` (s), as percent of the first value per hour."""
    if len(t) < 2 or t[-1] - t[0] <= 0:
        return float("nan")
    slope = np.polyfit(t, rss, 1)[0]
    return float(slope * 3600.0 / rss[0] * 100.0)


def summarise(samples: list[dict[str, Any]], warmup_s: float) -> dict[str, Any]:
    roles = [p["role"] for p in samples[0]["processes"]]
    after = [s for s in samples if s["t"] >= warmup_s] or samples[-1:]
    out: dict[str, Any] = {}
    for k, role in enumerate(roles):
        t = np.array([s["t"] for s in after])
        rss = np.array([s["processes"][k]["rss_mib"] for s in after])
        first, last = samples[0]["processes"][k], samples[-1]["processes"][k]
        out[role] = {
            "rss_start_mib": round(first["rss_mib"], 1), "rss_at_warmup_mib": round(float(rss[0]), 1),
            "rss_end_mib": round(last["rss_mib"], 1), "rss_max_mib": round(float(rss.max()), 1),
            "growth_percent_per_hour": round(growth_percent_per_hour(t, rss), 2),
            "fds": [first["fds"], last["fds"]], "threads": [first["threads"], last["threads"]],
            "gl_contexts": [first["gl_contexts"], last["gl_contexts"]],
        }
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--minutes", type=float, default=60.0, help="how long to train (default 60)")
    p.add_argument("--warmup-minutes", type=float, default=10.0, help="growth is measured after this (default 10)")
    p.add_argument("--sample-every", type=float, default=30.0, help="seconds between samples (default 30)")
    p.add_argument("--config", default="configs/mujoco/slide.yaml")
    p.add_argument("--out", help="run directory (default: a temporary one, removed at the end)")
    p.add_argument("--set", dest="overrides", nargs="+", action="extend", default=[], metavar="KEY=VALUE")
    args = p.parse_args()
    sets = ["env.workers=2", "env.mujoco.workers=1", "train.total_samples=1000000000", "train.progress=false",
            "train.final_eval_episodes=0", "train.torch_threads=1", *args.overrides]
    cfg = load_config(args.config, sets)
    if cfg.env.workers < 2:
        raise SystemExit("soak.py: env.workers must be >= 2 (the soak watches rollout worker processes)")
    duration, every, warmup = args.minutes * 60.0, args.sample_every, args.warmup_minutes * 60.0
    samples: list[dict[str, Any]] = []
    t0 = time.monotonic()
    state = {"next": 0.0, "stopping": False}

    def after_iteration(counters: dict[str, Any], env: Any) -> None:
        now = time.monotonic() - t0
        if now >= state["next"]:
            state["next"] = now + every
            procs = []
            for k, res in enumerate(env.resources()):
                role = "trainer (shard 0)" if res["pid"] == os.getpid() else f"worker (shard {k})"
                procs.append({"role": role, "pid": res["pid"], "gl_contexts": res["gl_contexts"],
                              **process_sample(res["pid"])})
            samples.append({"t": round(now, 1), "iteration": counters["iteration"], "samples": counters["samples"],
                            "processes": procs})
            print(f"[soak] {now / 60:5.1f} min, iteration {counters['iteration']}: "
                  + ", ".join(f"{q['role']} {q['rss_mib']:.0f} MiB {q['fds']} fds {q['gl_contexts']} GL"
                              for q in procs), file=sys.stderr, flush=True)
        if now >= duration and not state["stopping"]:
            state["stopping"] = True
            os.kill(os.getpid(), signal.SIGTERM)  # the preemption path: the run ends with its checkpoint

    with tempfile.TemporaryDirectory(prefix="mjswarm-soak-") as tmp:
        run_dir = Path(args.out or Path(tmp) / "run")
        try:
            counters = train(cfg, run_dir, after_iteration=after_iteration)
        except Preempted as exc:
            counters = {"iteration": exc.iteration}
        checkpointed = (run_dir / "checkpoints" / "last.pt").is_file()
    wall = time.monotonic() - t0
    summary = summarise(samples, warmup)
    ok = all(s["growth_percent_per_hour"] < GROWTH_LIMIT and s["fds"][1] <= s["fds"][0] + 2
             and s["gl_contexts"][1] == s["gl_contexts"][0] for s in summary.values())
    result = {
        "config": args.config, "overrides": sets, "minutes": args.minutes, "warmup_minutes": args.warmup_minutes,
        "wall_s": round(wall, 1), "iterations": counters["iteration"], "samples": samples[-1]["samples"],
        "agent_samples_per_s": round(samples[-1]["samples"] / max(samples[-1]["t"], 1e-9), 1),
        "ended_with_checkpoint": checkpointed, "growth_limit_percent_per_hour": GROWTH_LIMIT, "ok": ok,
        "summary": summary, "samples_over_time": samples,
    }
    print(json.dumps(result, indent=1))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
