"""Where do a policy's missed targets lie? A census of the targets an exploration episode leaves.

Each policy plays --episodes deterministic episodes of its task from one evaluation seed (as ``mjswarm-eval`` plays
them: ``mjswarm.learn.evaluate``, the same layouts for every policy). Every target still there at the end is
counted once: unreachable (no legal rover position collects it), or by how close any rover's centre came to it
at the start or at a step's end (a target is collected only where a step ends within ``env.target_radius``):
within 2 m, 2-5, 5-10, 10-20 (still inside the LIDAR's range) or farther. Writes OUT/miss_census.json and a
table, OUT/miss_census.md.

    .venv/bin/python scripts/miss_census.py --out results/learner_detector \\
        --policies results/baselines/policies/thesis_rich_ippo_s0.pt planner [--episodes 32] [--seed 20261215]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from mjswarm.atomic import atomic_write_text
from mjswarm.config import load_config
from mjswarm.learn.evaluate import evaluate
from mjswarm.learn.named_policy import load_named_policy
from mjswarm.record.episode import EpisodeRecord

BANDS = ((0.0, 2.0), (2.0, 5.0), (5.0, 10.0), (10.0, 20.0), (20.0, np.inf))
"""Closest-approach bands in metres: a left target falls in the first whose upper edge it does not pass."""


def band_name(low: float, high: float) -> str:
    return f"passed beyond {low:g} m" if np.isinf(high) else f"passed within {low:g}-{high:g} m"


def census(record: EpisodeRecord, rover_radius: float, target_radius: float) -> dict[str, int]:
    """One episode's targets: collected, left unreachable, and left per closest-approach band."""
    targets = np.asarray(record.layout.targets, dtype=float)
    left = record.alive[-1]
    reachable = record.layout.reachable(rover_radius, target_radius)
    closest = np.linalg.norm(record.positions[:, :, None, :] - targets[None, None], axis=-1).min(axis=(0, 1))
    out = {"targets": len(targets), "collected": int((~left).sum()), "unreachable": int((left & ~reachable).sum())}
    for low, high in BANDS:
        out[band_name(low, high)] = int((left & reachable & (closest > low) & (closest <= high)).sum())
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--policies", nargs="+", required=True, help="checkpoints or scripted names (planner ...)")
    parser.add_argument("--config", default="configs/ippo.yaml", help="the task's env for scripted policies")
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--seed", type=int, default=20261215)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    env_cfg = load_config(args.config).env
    summary = {"command": " ".join(["scripts/miss_census.py", *(argv if argv is not None else sys.argv[1:])]),
               "episodes": args.episodes, "seed": args.seed, "policies": {}}
    for name in args.policies:
        policy, config = load_named_policy(name, env_cfg)
        cfg = config.env if config is not None else env_cfg
        result = evaluate(policy, cfg, args.episodes, seed=args.seed)
        rows = [census(rec, cfg.rover_radius, cfg.target_radius) for rec in result.trajectories]
        summary["policies"][name] = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
        print(name, summary["policies"][name], flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "miss_census.json", json.dumps(summary, indent=1) + "\n")
    keys = list(next(iter(summary["policies"].values())))
    lines = [f"Targets per episode (mean of {args.episodes} deterministic episodes from evaluation seed {args.seed}; "
             f"`{summary['command']}`). A target left is counted by how close any rover's centre came to it at a "
             "step's end.", "", "| policy | " + " | ".join(keys) + " |", "|" + " --- |" * (len(keys) + 1)]
    for name, row in summary["policies"].items():
        lines.append(f"| {name} | " + " | ".join(f"{row[k]:.1f}" for k in keys) + " |")
    atomic_write_text(args.out / "miss_census.md", "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
