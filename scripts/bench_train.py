"""Time one full training iteration (collect ~4,800 agent-samples + update) per learner config.

    .venv/bin/python scripts/bench_train.py [--iters 2] [--only mappo_default ...]

Each config runs in a fresh subprocess so peak RSS is its own. Prints one JSON object keyed by
config (ippo_thesis, ippo_previous, mappo_previous, ippo_feedforward, mappo_feedforward, ippo_default,
mappo_default, the defaults on two worker processes; mappo_thesis with --only) with iter_s (the median of the
iterations after the first), first_iter_s (includes one-time warm-up), collect_s, samples_per_s, training_min
(the config's train.total_samples at that rate) and peak_rss_mib, and ``ratios``: each default's samples/s over
its earlier defaults', measured in this run.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {
    "ippo_thesis": ("configs/thesis/ippo_mixed_rich.yaml", []),
    "mappo_thesis": ("configs/thesis/mappo_mixed_rich.yaml", []),
    "ippo_previous": ("configs/previous.yaml", ["algo.name=ippo", "env.occupancy_grid=false"]),
    "mappo_previous": ("configs/previous.yaml", []),
    "ippo_default": ("configs/ippo.yaml", []),
    "mappo_default": ("configs/default.yaml", []),
    "ippo_feedforward": ("configs/feedforward_ippo.yaml", []),
    "mappo_feedforward": ("configs/feedforward.yaml", []),
    "ippo_default_workers2": ("configs/ippo.yaml", ["env.workers=2"]),
    "mappo_default_workers2": ("configs/default.yaml", ["env.workers=2"]),
}
"""``*_previous``: the defaults before issue #10's studies, ``*_feedforward`` the defaults before issue #23's GRU
recipe, each timed in the same run for the ratios; ``*_workers2``:
the defaults with the environments in two worker processes (env.workers=2, bit-identical results)."""
DEFAULT_RUN = ["ippo_thesis", "ippo_previous", "mappo_previous", "ippo_feedforward", "mappo_feedforward",
               "ippo_default", "mappo_default", "ippo_default_workers2", "mappo_default_workers2"]
"""What a plain run times (mappo_thesis takes minutes per iteration: ask for it with --only)."""


def bench_one(name: str, iters: int, threads: int | None = None, extra: list[str] | None = None) -> dict:
    import torch

    from mjswarm.config import load_config
    from mjswarm.envs import make_env
    from mjswarm.learn.ppo import PPO

    path, overrides = CONFIGS[name]
    threads_set = [f"train.torch_threads={threads}"] if threads else []
    cfg = load_config(ROOT / path, [*overrides, "train.device=cpu", *threads_set, *(extra or [])])
    torch.set_num_threads(cfg.train.torch_threads)
    env = make_env(cfg.env)
    learner = PPO(cfg.algo, cfg.env, "cpu", seed=0)
    obs = env.reset(0)
    steps = cfg.algo.rollout_steps(cfg.env)
    samples = steps * cfg.env.num_envs * cfg.env.num_agents
    times, collect_s = [], []
    for _ in range(iters):
        t0 = time.perf_counter()
        buf, obs, _ = learner.collect(env, obs, steps)
        t1 = time.perf_counter()
        learner.update(buf)
        times.append(time.perf_counter() - t0)
        collect_s.append(t1 - t0)
    env.close()
    rss_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    iter_s = float(np.median(times[1:] or times))
    samples_per_s = samples / iter_s
    return {
        "config": path,
        "overrides": [*overrides, *(extra or [])],
        "samples": samples,
        "iters": iters,
        "iter_s": round(iter_s, 3),
        "first_iter_s": round(times[0], 3),
        "collect_s": round(float(np.median(collect_s[1:] or collect_s)), 3),
        "samples_per_s": round(samples_per_s, 1),
        "total_samples": cfg.train.total_samples,
        # the config's whole training at this rate (checkpoints and the final evaluation aside)
        "training_min": round(cfg.train.total_samples / samples_per_s / 60, 1),
        "peak_rss_mib": round(rss_kib / 1024, 1),
        "torch_threads": cfg.train.torch_threads,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--iters", type=int, default=4, help="iterations per config; the median after the first is reported")
    p.add_argument("--only", nargs="+", choices=list(CONFIGS), help="bench these configs only")
    p.add_argument("--threads", type=int, help="torch threads of every config (default: its train.torch_threads)")
    p.add_argument("--set", nargs="+", default=[], metavar="KEY=VALUE", help="overrides applied to every config")
    p.add_argument("--one", choices=list(CONFIGS), help=argparse.SUPPRESS)  # the child process
    args = p.parse_args()
    if args.one:
        print(json.dumps(bench_one(args.one, args.iters, args.threads, args.set)))
        return
    out: dict = {}
    for name in args.only or DEFAULT_RUN:
        child = subprocess.run(
            [sys.executable, __file__, "--one", name, "--iters", str(args.iters),
             *(["--threads", str(args.threads)] if args.threads else []), *(["--set", *args.set] if args.set else [])],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        if child.returncode != 0:
            raise SystemExit(f"{name} failed:\n{child.stderr}")
        out[name] = json.loads(child.stdout.strip().splitlines()[-1])
        print(f"{name}: {out[name]['iter_s']} s/iter", file=sys.stderr)
    pairs = [(f"{a}_default", f"{a}_{b}") for a in ("ippo", "mappo") for b in ("previous", "feedforward")]
    pairs += [(f"{a}_default_workers2", f"{a}_default") for a in ("ippo", "mappo")]
    out["ratios"] = {f"{x}/{y}": round(out[x]["samples_per_s"] / out[y]["samples_per_s"], 2)
                     for x, y in pairs if x in out and y in out}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
