"""BenchMARL's algorithms trained on an mjswarm task and scored under the task's protocol; writes JSON.

For each algorithm (default: BenchMARL's MAPPO, IPPO and MASAC) and seed: BenchMARL's ``Experiment`` with its own
yaml configs (algorithm, MLP actor and critic, experiment), on ``MjswarmTask[TASK]`` (the task's environment with
the occupancy grid off: BenchMARL's MLP critics take the observations), on --envs environments on the CPU, for
--samples agent-samples (frames x rovers); its other settings stay BenchMARL's defaults except the on-policy
batch (one 100-step episode per environment; off-policy keeps BenchMARL's 6,000 frames between its 1,000
optimiser steps). The trained policy is then played under the task's
protocol by ``mjswarm.learn.evaluate`` (the task's held-out evaluation seed and episodes, deterministic actions),
the way ``mjswarm-bench`` plays mjswarm's own policies. Each (algorithm, seed) writes OUT/runs/ALGO_sSEED.json
when it finishes (a rerun skips finished ones), with its learning curve (BenchMARL's mean return after every
batch, ``ReturnCurve``, whole across resumes); OUT/summary.json has training samples/s and the primary metric
(mean and 95% CI over seeds x episodes) per algorithm.

A killed training resumes: BenchMARL checkpoints every --checkpoint-batches collected batches (its own
``checkpoint_interval``, the last one kept) under OUT/benchmarl/ALGO_sSEED, and a rerun restores the newest
(``restore_file``): losses, optimisers, replay buffer, collector and frame count. BenchMARL does not keep its
random state there, so a resumed run is not bit-identical to an uninterrupted one. Training time is BenchMARL's
``total_time`` (its iterations' wall time, summed over the sessions). The trained policy's weights go to
OUT/policies/ALGO_sSEED.pt (``load_trained_policy`` rebuilds it); the BenchMARL folders hold no result.

    .venv/bin/python scripts/benchmarl_compare.py --out results/benchmarl [--task thesis_rich]
        [--algorithms mappo ippo masac] [--seeds 0 1 2] [--samples 5000000] [--envs 16] [--episodes N]
        [--checkpoint-batches 20]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mjswarm.atomic import atomic_write_text
from mjswarm.benchmarl_policy import (
    ALGORITHMS,
    BenchmarlPolicy,
    ReturnCurve,
    build_experiment,
    experiment_config,
    latest_checkpoint,
    load_trained_policy,
)
from mjswarm.learn.evaluate import evaluate
from mjswarm.stats import mean_ci95
from mjswarm.tasks import get_task

__all__ = ["load_trained_policy", "latest_checkpoint", "main", "score", "train_and_score"]


def score(policy: BenchmarlPolicy, task: str, episodes: int | None) -> list[float]:
    """The policy's primary metric per episode under the task's protocol (its held-out seed, deterministic)."""
    spec = get_task(task)
    protocol = spec.protocol
    result = evaluate(policy, spec.env_config(), episodes or protocol.episodes, seed=protocol.seed)
    return [float(r[protocol.metric]) for r in result.records]


def train_and_score(task: str, algorithm: str, seed: int, samples: int, envs: int, episodes: int | None,
                    folder: Path, policy_file: Path, checkpoint_batches: int = 20) -> dict[str, Any]:
    """Train (resuming from ``folder``'s newest checkpoint), save the policy's weights to ``policy_file``, score
    it; the finished run's checkpoints are deleted."""
    config = experiment_config(task, algorithm, samples, envs, folder, checkpoint_batches)
    if config.restore_file is not None:
        print(f"{algorithm} seed {seed}: resuming from {config.restore_file}", file=sys.stderr, flush=True)
    curve = ReturnCurve()
    experiment = build_experiment(task, algorithm, seed, config, callbacks=[curve])
    resumed_frames = experiment.total_frames
    experiment.run()
    policy_file.parent.mkdir(parents=True, exist_ok=True)
    partial = policy_file.with_suffix(".partial")
    torch.save(experiment.policy.state_dict(), partial)
    partial.replace(policy_file)
    for checkpoint in folder.glob("*/checkpoints/checkpoint_*.pt"):
        checkpoint.unlink()
    values = score(BenchmarlPolicy(experiment.policy), task, episodes)
    n = get_task(task).env_config().num_agents
    return {"task": task, "algorithm": algorithm, "seed": seed, "agent_samples": experiment.total_frames * n,
            "train_s": round(experiment.total_time, 1),
            "agent_samples_per_s": round(experiment.total_frames * n / experiment.total_time, 1),
            "resumed_from_agent_samples": resumed_frames * n, "policy": str(policy_file),
            "metric": get_task(task).protocol.metric, "episodes": values, "mean": float(np.mean(values)),
            "curve": {"agent_samples": [frames * n for frames, _ in curve.rows],
                      "mean_return": [value for _, value in curve.rows]}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True)
    p.add_argument("--task", default="thesis_rich")
    p.add_argument("--algorithms", nargs="+", default=list(ALGORITHMS), choices=list(ALGORITHMS))
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--samples", type=int, default=5_000_000, help="agent-samples per training (the IPPO baselines')")
    p.add_argument("--envs", type=int, default=16, help="environments per collector (mjswarm's default)")
    p.add_argument("--episodes", type=int, help="evaluation episodes (default: the task's protocol)")
    p.add_argument("--checkpoint-batches", type=int, default=20,
                   help="collected batches between checkpoints (a rerun resumes from the newest)")
    args = p.parse_args(argv)
    torch.set_num_threads(int(os.environ.get("MJSWARM_TORCH_THREADS", "1")))
    out = Path(args.out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    for algorithm in args.algorithms:
        for seed in args.seeds:
            path = out / "runs" / f"{algorithm}_s{seed}.json"
            if path.is_file():
                continue
            record = train_and_score(args.task, algorithm, seed, args.samples, args.envs, args.episodes,
                                     out / "benchmarl" / f"{algorithm}_s{seed}",
                                     out / "policies" / f"{algorithm}_s{seed}.pt", args.checkpoint_batches)
            given = argv if argv is not None else sys.argv[1:]
            record["command"] = " ".join([".venv/bin/python scripts/benchmarl_compare.py", *given])
            atomic_write_text(path, json.dumps(record, indent=1) + "\n")
            print(f"{algorithm} seed {seed}: {record['mean']:.1f} {record['metric']} "
                  f"({record['agent_samples_per_s']:.0f} agent-samples/s)", file=sys.stderr, flush=True)
    summary: dict[str, Any] = {"task": args.task, "algorithms": {}}
    for algorithm in args.algorithms:
        runs = [json.loads((out / "runs" / f"{algorithm}_s{s}.json").read_text()) for s in args.seeds]
        mean, half = mean_ci95([v for r in runs for v in r["episodes"]])
        summary["algorithms"][algorithm] = {
            "seeds": args.seeds, "agent_samples": runs[0]["agent_samples"], "metric": runs[0]["metric"],
            "mean": round(mean, 2), "ci95_half_width": round(half, 2),
            "agent_samples_per_s": round(float(np.mean([r["agent_samples_per_s"] for r in runs])), 1)}
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
