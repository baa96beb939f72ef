"""Train, evaluate and report: the default learner against the thesis preset at one sample budget.

    .venv/bin/python scripts/reproduce_results.py --samples 40000 --seeds 0 1 2 [--out runs/results]

MAPPO, mixed reward, rich layouts, 7 rovers (configs/default.yaml vs configs/thesis/mappo_mixed_rich.yaml).
Each run is an ``mjswarm-train`` subprocess (a finished run is reused, a killed one resumed);
every final policy is evaluated deterministically on rich layouts and on the fixed layout, and a
random policy gives the floor. Writes RESULTS.md (all numbers from this script) and
results_curve.png next to it, plus results.json with every per-episode record.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mjswarm.config import load_config  # noqa: E402
from mjswarm.learn.evaluate import evaluate, mean_ci95  # noqa: E402
from mjswarm.learn.policy import RandomPolicy, load_policy  # noqa: E402
from mjswarm.record.plots import plot_curves, read_metrics  # noqa: E402

LEARNERS = {
    "default": "configs/default.yaml",
    "thesis": "configs/thesis/mappo_mixed_rich.yaml",
    "default_long": "configs/default.yaml",  # the default learner again, at --long-samples
}
METRICS = ("targets_explored", "agent_collisions", "obstacle_collisions")


def train_run(label: str, seed: int, samples: int, out: Path) -> tuple[Path, float]:
    run_dir = out / f"{label}_{samples}_s{seed}"  # the budget is in the name: a finished run is only reused as is
    if (run_dir / "checkpoints" / "final.pt").is_file():
        return run_dir, float(read_metrics(run_dir / "metrics.csv")["wall_s"][-1])
    sets = [
        f"train.total_samples={samples}",
        f"train.seed={seed}",
        "train.final_eval_episodes=0",
        "train.progress=false",
        "train.device=cpu",
    ]
    if (run_dir / "checkpoints" / "last.pt").is_file():
        cmd = ["--resume", str(run_dir), "--set", *sets]
    else:
        cmd = ["--config", LEARNERS[label], "--out", str(run_dir), "--set", *sets]
    print(f"[{time.strftime('%H:%M:%S')}] training {run_dir.name}", file=sys.stderr, flush=True)
    subprocess.run([sys.executable, "-m", "mjswarm.cli.train", *cmd], cwd=ROOT, check=True)
    return run_dir, float(read_metrics(run_dir / "metrics.csv")["wall_s"][-1])


def per_episode(records: list[dict], key: str) -> list[float]:
    return [r[key] for r in records]


def fmt(mean: float, ci: float) -> str:
    return f"{mean:.1f}" if not np.isfinite(ci) else f"{mean:.1f} ± {ci:.1f}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--samples", type=int, default=40_000, help="agent-samples per training run")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--out", default="runs/results")
    p.add_argument("--results", default="RESULTS.md")
    p.add_argument("--learners", nargs="+", default=["default", "thesis"], choices=["default", "thesis"])
    p.add_argument("--long-samples", type=int, default=0,
                   help="also train the default learner for this many agent-samples (0: no)")
    args = p.parse_args()
    if args.long_samples > 0:
        args.learners.append("default_long")
    out = ROOT / args.out
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.time()

    env_rich = load_config(ROOT / LEARNERS["default"]).env  # MAPPO mixed, rich, 7 rovers, 100 steps
    env_fixed = load_config(ROOT / LEARNERS["default"], ["env.layout.mode=fixed"]).env
    runs: dict[str, list[dict]] = {}
    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for label in args.learners:
        runs[label], curves[label] = [], []
        for seed in args.seeds:
            budget = args.long_samples if label == "default_long" else args.samples
            run_dir, wall = train_run(label, seed, budget, out)
            m = read_metrics(run_dir / "metrics.csv")
            ok = np.isfinite(m["targets_explored"])
            curves[label].append((m["samples"][ok], m["targets_explored"][ok]))
            policy = load_policy(run_dir / "checkpoints" / "final.pt")
            rich = evaluate(policy, env_rich, args.eval_episodes, seed=10_000, trajectories=False)
            fixed = evaluate(policy, env_fixed, args.eval_episodes, seed=10_000, trajectories=False)
            runs[label].append(
                {
                    "seed": seed,
                    "run_dir": str(run_dir),
                    "train_wall_s": wall,
                    "samples": int(m["samples"][-1]),
                    "iterations": int(m["iteration"][-1]),
                    "rich": rich.records,
                    "fixed": fixed.records,
                }
            )
    rand_rich = evaluate(RandomPolicy(seed=0), env_rich, args.eval_episodes, seed=10_000, trajectories=False)
    rand_fixed = evaluate(RandomPolicy(seed=0), env_fixed, args.eval_episodes, seed=10_000, trajectories=False)

    png = Path(args.results).with_name("results_curve.png")
    plot_curves(
        curves,
        ROOT / png,
        "targets explored per episode (training, stochastic)",
        title="MAPPO, mixed reward, rich layouts, 7 rovers",
    )
    (out / "results.json").write_text(
        json.dumps({"runs": runs, "random": {"rich": rand_rich.records, "fixed": rand_fixed.records}}, indent=1)
    )

    def seed_stat(label: str, split: str, key: str) -> tuple[float, float]:
        return mean_ci95([np.mean(per_episode(r[split], key)) for r in runs[label]])

    lines = [
        "# Results: the default learner against the thesis preset",
        "",
        "Generated by `scripts/reproduce_results.py` (every number below comes from that script):",
        "",
        "```",
        f".venv/bin/python scripts/reproduce_results.py --samples {args.samples} "
        f"--seeds {' '.join(map(str, args.seeds))} --eval-episodes {args.eval_episodes}"
        + (f" --long-samples {args.long_samples}" if args.long_samples else ""),
        "```",
        "",
        "Task: MAPPO, mixed reward, rich layouts, 7 rovers, 100 steps, "
        f"{env_rich.layout.num_targets} targets per layout. "
        f"Learners: `{LEARNERS['default']}` (shared-grid critic, GAE, value norm, ...) and "
        f"`{LEARNERS['thesis']}` (Algorithm 1 exactly: Table A.2 CNN per agent-sample, rewards-to-go, lr 0.005).",
        f"Budget: **{args.samples:,} agent-samples per run** "
        + (f"(default_long: {args.long_samples:,}) " if args.long_samples else "")
        +
        f"(about {args.samples / 700:.0f} episodes of 7 rovers x 100 steps), seeds {args.seeds}, "
        "on a 2-core CPU machine shared with other work (wall times include that contention). "
        "The thesis trained for ~1.2-2 x 10^5 episodes, i.e. roughly "
        f"{1.2e5 * 700 / args.samples:,.0f}-{2e5 * 700 / args.samples:,.0f} x this budget.",
        "",
        f"Evaluation: deterministic policy (the mean action), {args.eval_episodes} episodes per seed on fresh rich "
        "layouts (eval seed 10000) and on the fixed layout (`env.layout.mode=fixed`, layout seed 0). "
        "Cells: mean over seeds of each seed's per-episode mean, ± the 95% CI over seeds (Student t).",
        "",
        "| learner | seeds | samples / run | train wall s / run | targets (rich) | agent-agent coll. (rich) "
        "| obstacle coll. (rich) | targets (fixed map) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label in args.learners:
        rs = runs[label]
        cells = [fmt(*seed_stat(label, "rich", k)) for k in METRICS]
        lines.append(
            f"| {label} | {len(rs)} | {rs[0]['samples']:,} | {np.mean([r['train_wall_s'] for r in rs]):.0f} | "
            f"{' | '.join(cells)} | {fmt(*seed_stat(label, 'fixed', 'targets_explored'))} |"
        )
    rr = [fmt(*mean_ci95(per_episode(rand_rich.records, k))) for k in METRICS]
    rf = fmt(*mean_ci95(per_episode(rand_fixed.records, "targets_explored")))
    lines.append(f"| random actions | - | 0 | 0 | {' | '.join(rr)} | {rf} |")
    lines += [
        "",
        "(random actions: ± is the 95% CI over episodes.)",
        "",
        "Per seed (targets explored, rich / fixed):",
        "",
    ]
    for label in args.learners:
        per = ", ".join(
            f"s{r['seed']}: {np.mean(per_episode(r['rich'], 'targets_explored')):.1f} / "
            f"{np.mean(per_episode(r['fixed'], 'targets_explored')):.1f}"
            for r in runs[label]
        )
        lines.append(f"- {label}: {per}")
    reach = np.mean(per_episode(rand_fixed.records, "reachable_targets"))
    best = {label: seed_stat(label, "fixed", "targets_explored")[0] for label in args.learners}
    lines += [
        "",
        f"![learning curves]({png.name})",
        "",
        "## Where we stand",
        "",
        "The thesis's best 7-rover policies explore 113-115 of 141 targets in 100 steps on its fixed map, after "
        "~10^5 episodes on V100 GPUs. Our policies explore "
        + ", ".join(f"{best[k]:.1f} ({k}, {runs[k][0]['samples']:,} samples)" for k in args.learners)
        + f" of {reach:.0f} reachable targets on our fixed layout; these are early-training numbers, not converged "
        "policies, so they say which learner is faster per sample, not where either plateaus.",
        f"Total wall time of this script: {time.time() - t_start:.0f} s.",
        "",
    ]
    (ROOT / args.results).write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
