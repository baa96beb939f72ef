"""Assemble RESULTS.md from the committed results: the baselines and the learner studies.

    .venv/bin/python scripts/write_results.py

Reads ``results/baselines/manifest.json`` (``scripts/export_baselines.py``) and the "Learner
settings" tables of ``results/learner_ippo/report.md`` and ``results/learner_mappo/report.md``
(``mjswarm-ablate``), adds for every study arm the ``mjswarm-train`` call that trains it alone,
and evaluates random actions on the baselines' evaluation layouts as the floor. Every number in
RESULTS.md comes from those files or from this script.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

from export_baselines import yaml_value  # noqa: E402

from mjswarm.ablate.grid import load_grid  # noqa: E402
from mjswarm.config import load_config  # noqa: E402
from mjswarm.learn.evaluate import evaluate  # noqa: E402
from mjswarm.policies import RandomPolicy  # noqa: E402
from mjswarm.stats import mean_ci95  # noqa: E402

STUDIES = ("learner_ippo", "learner_mappo")


def section(report: Path, title: str) -> str:
    """The body of ``## title`` in a report (up to the next ``## ``)."""
    text = report.read_text()
    start = text.index(f"## {title}\n") + len(title) + 4
    end = text.find("\n## ", start)
    return text[start: end if end >= 0 else len(text)].strip()


def arm_commands(grid_file: Path) -> dict[str, str]:
    """Arm -> the mjswarm-train call that trains that arm's seed 0 outside the grid."""
    grid = load_grid(grid_file)
    axis = grid.axis(grid.report.learner_axis)
    base = Path(grid.base_path).resolve().relative_to(ROOT)
    out = {}
    for value, sets in axis.values.items():
        merged = {**grid.overrides, **sets, "train.total_samples": grid.budgets.train_samples}
        out[value] = f"mjswarm-train --config {base} --set " + " ".join(
            f"{k}={yaml_value(v)}" for k, v in merged.items() if k not in ("train.checkpoint_every", "train.device"))
    return out


def random_floor(episodes: int, seed: int) -> tuple[float, float]:
    cfg = load_config(ROOT / "configs" / "default.yaml")
    result = evaluate(RandomPolicy(cfg.env.max_action, seed=0), cfg.env, episodes, seed=seed, trajectories=False)
    return mean_ci95([r["targets_explored"] for r in result.records])


def ran(grid: str) -> str:
    """The command that last ran the grid ``grid`` (its output directory's command.txt, as the report quotes it)."""
    return (ROOT / "results" / grid / "command.txt").read_text().strip()


def check_seed(runs: list[dict]) -> str:
    """`` --check-seed S`` when the manifest carries export_baselines' unseen-layout check (its seed S), else ''."""
    seeds = [r["eval"]["kinematic_unseen"]["seed"] for r in runs if "kinematic_unseen" in r["eval"]]
    return f" --check-seed {seeds[0]}" if seeds else ""


def main() -> None:
    manifest = json.loads((ROOT / "results" / "baselines" / "manifest.json").read_text())
    runs = manifest["runs"]
    grid = load_grid(ROOT / "configs" / "ablations" / "baselines.yaml")
    floor, floor_ci = random_floor(grid.budgets.eval_episodes, grid.budgets.eval_seed)
    budgets = ", ".join(f"{algo.upper()} {samples:,}" for algo, samples in
                        dict.fromkeys((r["algo"], r["agent_samples"]) for r in runs))
    counts = sorted({r["agent_samples"] for r in runs})
    samples = f"{counts[0] / 1e6:.0f}" + (f"-{counts[-1] / 1e6:.0f}" if counts[-1] != counts[0] else "") + " x 10^6"
    parts = [
        "# Results",
        "Every number below comes from a committed file written by a command in this repository; "
        "this page is assembled by `.venv/bin/python scripts/write_results.py`.",
        "## Baselines on the thesis task",
        "Task: 7 rovers, 140 targets, rich layouts (new targets and rocks every episode), mixed reward, 100 steps "
        "(the thesis's Table 1). Learners: `configs/default.yaml` (MAPPO) and `configs/ippo.yaml` (IPPO), 3 seeds "
        f"each; agent-samples per run: {budgets}. Evaluation: deterministic actions on "
        f"{grid.budgets.eval_episodes} rich layouts of evaluation seed {grid.budgets.eval_seed}, never used in "
        f"training. Random actions (one seed) on the same layouts: {floor:.1f} ± {floor_ci:.1f} targets.",
        f"```\n{ran('baselines')}\n.venv/bin/python scripts/export_baselines.py{check_seed(runs)}\n```",
        "\n".join(line for line in (ROOT / "results" / "baselines" / "baselines.md").read_text().splitlines()[2:]
                  if not line.startswith("Written by")).strip()
        .replace("](training_curves.png)", "](results/baselines/training_curves.png)")
        .replace("](report.md)", "](results/baselines/report.md)"),
        "Each policy's own training and evaluation commands are in `results/baselines/manifest.json`. "
        "For scale: the thesis's best 7-rover policies explored 113-115 of 141 targets of its one fixed map "
        f"after ~10^5 episodes (~10^8 agent-samples) on V100s; these run {samples} agent-samples on 2 CPU "
        "cores and are evaluated on layouts they never saw. The grid's report also deploys every policy "
        "with 3 to 20 rovers (70 steps, 100 targets; thesis Figs. 17-19): "
        "[results/baselines/report.md](results/baselines/report.md).",
        "![baseline training curves](results/baselines/training_curves.png)",
    ]
    for study in STUDIES:
        report = ROOT / "results" / study / "report.md"
        if not report.is_file():
            continue
        grid_file = ROOT / "configs" / "ablations" / f"{study}.yaml"
        grid = load_grid(grid_file)
        commands = arm_commands(grid_file)
        parts += [
            f"## Study: {grid.name}",
            grid.description.strip(),
            f"Budget: {grid.budgets.train_samples:,} agent-samples per run, seeds {grid.seeds}; evaluation: "
            f"{grid.budgets.eval_episodes} deterministic episodes per seed on rich layouts of evaluation seed "
            f"{grid.budgets.eval_seed}. Full report: [results/{study}/report.md](results/{study}/report.md). "
            "Rates and wall seconds are per training process, with two (at times three or four) sharing the "
            "2-core machine: compare them within a table, and see docs/lab-log.md for quiet-machine rates.",
            f"```\n{ran(study)}\n```",
            section(report, "Learner settings").split("\n\n", 1)[1],
            "Each row alone (seed 0; `--set train.seed=1`, `2` for the others):\n\n"
            + "\n".join(f"- `{arm}`: `{cmd}`" for arm, cmd in commands.items()),
            f"![{study} training curves](results/{study}/training_curves.png)",
        ]
    (ROOT / "RESULTS.md").write_text("\n\n".join(parts) + "\n")
    print(f"wrote {ROOT / 'RESULTS.md'}", file=sys.stderr)


if __name__ == "__main__":
    main()
