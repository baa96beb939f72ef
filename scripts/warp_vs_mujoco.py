"""Does a committed policy score the same on the warp backend as on the mujoco backend? Writes JSON and a table.

For each rung (slide, diffdrive on flat ground; terrain, diffdrive_terrain on each layout's heightfield) the policy
plays --episodes deterministic episodes from the same evaluation seed on both backends, as ``mjswarm-eval`` plays it
(``mjswarm.learn.evaluate``; the same layouts: the seed picks them, not the backend), with the raster occupancy
(the warp backend renders none). The summary holds each backend's mean and 95% CI per metric, the paired difference
of targets explored (same layout, both backends) and each run's wall time; OUT/runs/RUNG_BACKEND.json keeps every
episode's record. Rungs not run keep their entries of an existing OUT/summary.json (same policy, episodes, seed).

    .venv/bin/python scripts/warp_vs_mujoco.py --out results/warp [--policy P] [--episodes 20] [--seed 20261222]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from mjswarm.atomic import atomic_write_text
from mjswarm.learn.evaluate import evaluate
from mjswarm.learn.policy import Policy, load_policy
from mjswarm.stats import mean_ci95

ROVERS = {
    "slide": {"rover": "slide", "guidance_period": 0.5, "world": "flat"},
    "diffdrive": {"rover": "diffdrive", "guidance_period": 1.5, "world": "flat"},
    "terrain": {"rover": "slide", "guidance_period": 0.5, "world": "terrain"},
    "diffdrive_terrain": {"rover": "diffdrive", "guidance_period": 1.5, "world": "terrain"},
}
"""The rungs: env.mujoco settings over the policy's own (the presets configs/mujoco/*.yaml)."""
METRICS = ("targets_explored", "agent_collisions", "obstacle_collisions")


def run_eval(policy: Policy, backend: str, rover: dict, episodes: int, seed: int, out: Path,
             steps: int | None = None) -> float:
    """Wall seconds of one evaluation on ``backend`` with the ``rover`` rung's settings; its records go to ``out``."""
    env = policy.config.env
    env = dataclasses.replace(env, backend=backend, occupancy="raster", max_steps=steps or env.max_steps,
                              mujoco=dataclasses.replace(env.mujoco, **rover))
    env.validate()
    start = time.perf_counter()
    result = evaluate(policy, env, episodes, seed=seed, trajectories=False)
    wall = time.perf_counter() - start
    atomic_write_text(out, json.dumps({"backend": backend, **rover, "records": result.records}, indent=1) + "\n")
    return wall


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True)
    # the 5M feed-forward IPPO baseline these results were measured with (results/baselines moved on)
    p.add_argument("--policy", default="results/warp/policies/thesis_rich_ippo_s0.pt")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=20261222, help="evaluation seed (no study trains or scores on it)")
    p.add_argument("--rovers", nargs="+", default=list(ROVERS), choices=list(ROVERS))
    p.add_argument("--steps", type=int, help="guidance steps per episode (default: the policy's; smoke tests)")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    policy = load_policy(args.policy)
    out = Path(args.out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    summary: dict = {"policy": args.policy, "episodes": args.episodes, "seed": args.seed, "rovers": {}}
    if (out / "summary.json").exists():
        kept = json.loads((out / "summary.json").read_text())
        if all(kept.get(k) == summary[k] for k in ("policy", "episodes", "seed")):
            summary["rovers"] = {k: {**v, "command": v.get("command", kept.get("command"))}
                                 for k, v in kept["rovers"].items() if k not in args.rovers}
    command = " ".join([".venv/bin/python scripts/warp_vs_mujoco.py", *(argv if argv is not None else sys.argv[1:])])
    for rover in args.rovers:
        runs = {}
        for backend in ("mujoco", "warp"):
            path = out / "runs" / f"{rover}_{backend}.json"
            wall = run_eval(policy, backend, ROVERS[rover], args.episodes, args.seed, path, args.steps)
            records = json.loads(path.read_text())["records"]
            runs[backend] = {"wall_s": round(wall, 1), **{
                m: dict(zip(("mean", "ci95_half_width"), (round(v, 2) for v in mean_ci95([r[m] for r in records]))))
                for m in METRICS}}
            runs[backend]["targets"] = [r["targets_explored"] for r in records]
        diff = np.subtract(runs["warp"].pop("targets"), runs["mujoco"].pop("targets"))
        mean, half = mean_ci95(diff.tolist())
        summary["rovers"][rover] = {**runs, "targets_warp_minus_mujoco": {"mean": round(mean, 2),
                                                                          "ci95_half_width": round(half, 2)},
                                    "command": command}
        print(rover, json.dumps(summary["rovers"][rover]), file=sys.stderr, flush=True)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    lines = ["| rover | metric | mujoco | warp |", "|---|---|---|---|"]
    for rover, r in summary["rovers"].items():
        for m in METRICS:
            cell = [f"{r[b][m]['mean']:.1f} +- {r[b][m]['ci95_half_width']:.1f}" for b in ("mujoco", "warp")]
            lines.append(f"| {rover} | {m} | {cell[0]} | {cell[1]} |")
        d = r["targets_warp_minus_mujoco"]
        paired = f"{d['mean']:+.1f} +- {d['ci95_half_width']:.1f}"
        lines.append(f"| {rover} | targets, warp - mujoco (paired) | | {paired} |")
        lines.append(f"| {rover} | wall time (s) | {r['mujoco']['wall_s']:.0f} | {r['warp']['wall_s']:.0f} |")
    atomic_write_text(out / "table.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
