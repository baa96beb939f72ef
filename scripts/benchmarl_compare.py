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
batch, ``ReturnCurve``, whole across resumes). Every run then finished in OUT/runs, whichever command trained
it, is summed up in OUT/summary.json and OUT/summary.md (with OUT/curves.png, every run's return curve): per
algorithm the primary metric over seeds x episodes (mean with its 95% CI, IQM) and training samples/s; per run its
metric (mean, IQM, quartiles), samples/s and learning curve (mean return over the first tenth of the batches, its
peak and where, the last tenth against the tenth before: ``mjswarm.ablate.analyses.last_two_tenths``, the rule
every grid report applies).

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

from mjswarm.ablate.analyses import last_two_tenths, md_table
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
from mjswarm.stats import iqm, mean_ci95
from mjswarm.tasks import get_task

__all__ = ["latest_checkpoint", "load_trained_policy", "main", "score", "summarise", "train_and_score"]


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


def run_curve(out: Path, run: dict[str, Any]) -> list[dict[str, float]]:
    """A run's learning curve as rows of agent-samples and mean return: its JSON's ``curve``, or for a run that
    predates it, OUT/curves/ALGO_sSEED.csv (read from the progress line that training printed)."""
    if "curve" in run:
        c = run["curve"]
        return [{"agent_samples": s, "mean_return": np.nan if r is None else r}  # None: no episode finished
                for s, r in zip(c["agent_samples"], c["mean_return"], strict=True)]
    path = out / "curves" / f"{run['algorithm']}_s{run['seed']}.csv"
    if not path.is_file():
        return []
    rows = np.genfromtxt(path, delimiter=",", names=True)
    return [{"agent_samples": float(s), "mean_return": float(r)}
            for s, r in zip(np.atleast_1d(rows["agent_samples"]), np.atleast_1d(rows["mean_return"]))]


def curve_summary(curve: list[dict[str, float]]) -> dict[str, float | None]:
    """The mean return over the first tenth of the batches, the peak and the agent-samples it came at, and the
    last tenth against the tenth before (None where the curve has under 20 batches; no peak where no batch has a
    finite return)."""
    values = np.array([r["mean_return"] for r in curve], dtype=float)
    if not np.isfinite(values).any():  # no batch finished an episode (a tiny budget)
        return {"first_tenth": None, "peak": None, "peak_at": None, "last_tenth": None, "previous_tenth": None}
    peak = int(np.nanargmax(values))
    tenths = last_two_tenths(curve, "mean_return")
    head = values[: len(values) // 10]
    first = float(np.mean(head[np.isfinite(head)])) if len(values) >= 20 and np.isfinite(head).any() else None
    return {"first_tenth": first, "peak": float(values[peak]), "peak_at": float(curve[peak]["agent_samples"]),
            "last_tenth": None if tenths is None else tenths[0],
            "previous_tenth": None if tenths is None else tenths[1]}


def finished_runs(out: Path) -> list[dict[str, Any]]:
    """Every run's JSON in OUT/runs."""
    return [json.loads(p.read_text()) for p in sorted((out / "runs").glob("*_s*.json"))]


def summarise(out: Path, runs: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """Every finished run in OUT/runs (or ``runs``, read from there), per algorithm (metric over seeds x
    episodes, samples/s) and per run (metric, samples/s, ``curve_summary``)."""
    runs = finished_runs(out) if runs is None else runs
    tasks = sorted({r["task"] for r in runs})
    if len(tasks) > 1:
        raise ValueError(f"{out / 'runs'} holds runs of several tasks ({', '.join(tasks)}); give each task its --out")
    summary: dict[str, Any] = {"task": tasks[0] if tasks else None, "algorithms": {}, "runs": []}
    for algorithm in [a for a in ALGORITHMS if any(r["algorithm"] == a for r in runs)]:
        mine = sorted((r for r in runs if r["algorithm"] == algorithm), key=lambda r: r["seed"])
        values = [v for r in mine for v in r["episodes"]]
        mean, half = mean_ci95(values)
        summary["algorithms"][algorithm] = {
            "seeds": [r["seed"] for r in mine], "agent_samples": mine[0]["agent_samples"],
            "metric": mine[0]["metric"], "mean": mean, "ci95_half_width": half,
            "iqm": iqm(values),
            "agent_samples_per_s": round(float(np.mean([r["agent_samples_per_s"] for r in mine])), 1)}
        for r in mine:
            q1, q2, q3 = np.percentile(r["episodes"], [25, 50, 75])
            # unrounded: summary.md rounds once (a value rounded here first could round again the other way)
            curve = curve_summary(run_curve(out, r))
            summary["runs"].append({
                "algorithm": algorithm, "seed": r["seed"], "agent_samples": r["agent_samples"],
                "agent_samples_per_s": r["agent_samples_per_s"],
                "resumed_from_agent_samples": r.get("resumed_from_agent_samples", 0), "mean": r["mean"],
                "iqm": iqm(r["episodes"]), "quartiles": [float(q1), float(q2), float(q3)], **curve})
    return summary


def plot_return_curves(out: Path, path: Path, runs: list[dict[str, Any]] | None = None) -> bool:
    """Every finished run's return curve (OUT/runs, or ``runs`` read from there) against agent-samples, a
    colour per algorithm (False: no curve)."""
    from mjswarm.record.plots import plt

    runs = finished_runs(out) if runs is None else runs
    fig, ax = plt.subplots(figsize=(7, 3.8))
    drawn = False
    for colour, algorithm in zip(["tab:blue", "tab:orange", "tab:green", "tab:red"], ALGORITHMS):
        mine = [r for r in runs if r["algorithm"] == algorithm]
        for k, r in enumerate(mine):
            curve = [c for c in run_curve(out, r) if np.isfinite(c["mean_return"])]
            if curve:
                ax.plot([c["agent_samples"] for c in curve], [c["mean_return"] for c in curve], color=colour, lw=1,
                        alpha=0.8, label=f"{algorithm} (seeds {', '.join(str(r['seed']) for r in mine)})"
                        if k == 0 else None)
                drawn = True
    if drawn:
        ax.set_xlabel("agent-samples")
        ax.set_ylabel("BenchMARL mean episode return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
    plt.close(fig)
    return drawn


def summary_markdown(summary: dict[str, Any], curves: str | None = None) -> str:
    """summary.json as two tables, per algorithm and per run, and the figure ``curves`` (a path beside it)."""
    def num(v: float | None, digits: int = 1) -> str:
        return "—" if v is None else f"{v:,.{digits}f}"

    algorithms = summary["algorithms"]
    metric = next(iter(algorithms.values()))["metric"] if algorithms else "metric"
    per_algorithm = md_table(
        ["algorithm", "seeds", "agent-samples", f"{metric}: mean [95% CI]", "IQM", "agent-samples/s"],
        [[a, " ".join(map(str, s["seeds"])), f"{s['agent_samples']:,}",
          f"{s['mean']:.1f} [{s['mean'] - s['ci95_half_width']:.1f}, {s['mean'] + s['ci95_half_width']:.1f}]",
          num(s["iqm"]), num(s["agent_samples_per_s"], 0)] for a, s in algorithms.items()])
    per_run = md_table(
        ["algorithm", "seed", "mean", "IQM", "quartiles", "agent-samples/s", "return: first tenth", "peak (at)",
         "last tenth", "tenth before", "change"],
        [[r["algorithm"], str(r["seed"]), num(r["mean"]), num(r["iqm"]), " / ".join(f"{q:g}" for q in r["quartiles"]),
          num(r["agent_samples_per_s"], 0), num(r["first_tenth"]),
          "—" if r["peak"] is None else f"{r['peak']:.1f} ({r['peak_at'] / 1e6:.1f}M)", num(r["last_tenth"]),
          num(r["previous_tenth"]),
          "—" if r["last_tenth"] is None else f"{r['last_tenth'] - r['previous_tenth']:+.1f}"]
         for r in summary["runs"]])
    return (f"# BenchMARL on `{summary['task']}`\n\nWritten by `scripts/benchmarl_compare.py` from every run in "
            f"`runs/`. Metric: `{metric}` under the task's protocol. Return: BenchMARL's mean episode return after "
            "each collected batch; change = last tenth minus the tenth before (flat within +-2). Samples/s: "
            "BenchMARL's `total_time` summed over sessions, a lower bound where the run shared its host.\n\n"
            f"## Per algorithm\n\n{per_algorithm}\n\n## Per run\n\n{per_run}\n"
            + (f"\n![Each run's return against agent-samples]({curves})\n" if curves else ""))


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
    runs = finished_runs(out)
    summary = summarise(out, runs)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    curves = plot_return_curves(out, out / "curves.png", runs)
    atomic_write_text(out / "summary.md", summary_markdown(summary, "curves.png" if curves else None))
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
