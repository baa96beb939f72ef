"""``OUT/report.md``, ``OUT/results.csv``, ``OUT/episodes.csv`` and the PNGs, from the cell records."""

from __future__ import annotations

import platform
import time
from pathlib import Path
from typing import Any

import yaml

from mjswarm.ablate import analyses, plots
from mjswarm.ablate.cells import Cell
from mjswarm.ablate.grid import GridSpec
from mjswarm.ablate.tables import cell_rows, episode_rows, scenario_of, write_csv

Records = dict[str, dict[str, Any]]


def _train_budget(cells: list[Cell]) -> str:
    """The trainings' agent-sample budget: one number, or the range when axis values or ``amend`` set some."""
    budgets = sorted({c.config["train"]["total_samples"] for c in cells if c.kind == "train"})
    if len(budgets) == 1:
        return f"{budgets[0]:,} agent-samples"
    return f"{budgets[0]:,} to {budgets[-1]:,} agent-samples (the Trainings table gives each)"


def write_report(grid: GridSpec, grid_file: str, cells: list[Cell], records: Records, out: Path, command: str) -> Path:
    """Write every output; returns the report path."""
    out.mkdir(parents=True, exist_ok=True)
    scenario = scenario_of(cells)
    primary = scenario.label(scenario.primary)
    write_csv(out / "results.csv", cell_rows(grid, cells, records))
    write_csv(out / "episodes.csv", episode_rows(grid, cells, records))
    images: list[str] = []
    bars = f"{scenario.short}.png"  # the primary metric per setting; exploration: targets.png
    plots.plot_targets(grid, cells, records, out / bars)
    images.append(bars)
    if plots.plot_curves(grid, cells, records, out / "training_curves.png"):
        images.append("training_curves.png")

    status: dict[str, int] = {}
    for cell in cells:
        key = records.get(cell.id, {}).get("status", "missing")
        status[key] = status.get(key, 0) + 1
    wall = sum(r.get("wall_s", 0.0) for r in records.values())
    b = grid.budgets
    common = {"overrides": grid.overrides, "eval_overrides": grid.eval_overrides}
    parts = [
        f"# Ablation grid `{grid.name}`",
        grid.description.strip(),
        "## How this was produced",
        f"```\n{command}\n```",
        f"Grid file: `{grid_file}`; base config: `{grid.base or '(defaults)'}`. "
        f"Written {time.strftime('%Y-%m-%d %H:%M')} on `{platform.node()}` ({platform.machine()}).",
        f"Budgets: **{_train_budget(cells)} per training cell**, {b.eval_episodes} deterministic evaluation "
        f"episodes per evaluation cell (evaluation seed {b.eval_seed}), training seeds {grid.seeds}. "
        f"Cell compute summed over cells: {wall / 60:.1f} min.",
        grid.report.notes.strip(),
        "Settings common to every cell (`overrides`, then `eval_overrides` for evaluations):\n\n"
        f"```yaml\n{yaml.safe_dump(common, sort_keys=False, default_flow_style=None)}```",
        "Axes:\n\n" + analyses.md_table(
            ["axis", "stage", "varies on", "value", "overrides"],
            [[a.name, a.stage, ", ".join(a.backends or ["all"]), v, f"`{s}`" if s else "(reference)"]
             for a in grid.axes for v, s in a.values.items()]),
        "## Status\n\n" + analyses.md_table(["status", "cells"], [[k, str(v)] for k, v in sorted(status.items())]),
    ]
    failed = [(c, records[c.id]) for c in cells if records.get(c.id, {}).get("status") in ("failed", "blocked")]
    if failed:
        parts.append("Failed or blocked cells (full tracebacks in `cells/<id>.json`):\n\n" + analyses.md_table(
            ["cell", "status", "error"],
            [[c.id, r["status"], r.get("error", "").replace("|", "/").replace("\n", " ")[:300]] for c, r in failed]))
    if grid.report.thesis:
        parts.append("## Beside the thesis\n\nThesis numbers are single runs (the thesis's results table); "
                     "ours pool seeds x episodes (95% seed-clustered bootstrap CI).\n\n"
                     + analyses.thesis_table(grid, cells, records))
    if len(grid.train_backends) > 1 or len(grid.eval_backends) > 1:
        text, data = analyses.transfer(grid, cells, records)
        plots.plot_transfer(grid, data, analyses.train_backends_of(grid, cells), out / "transfer.png", primary)
        images.append("transfer.png")
        parts.append("## Transfer matrix\n\n" + text)
    if grid.report.knob_axis:
        parts.append(
            f"## Which knobs explain the gap\n\nEach value of axis `{grid.report.knob_axis}` changes one fidelity knob "
            "(toward or away from the kinematic model; see the grid file). Rows are ranked by how much the knob "
            f"shrinks the absolute gap in {primary}: a knob whose move toward the kinematic model closes the "
            "gap, or whose move away opens it, explains that much of it.\n\n"
            + analyses.knob_ranking(grid, cells, records))
    for name in grid.report.effect_axes:
        parts.append(f"## What `{name}` costs\n\nEach value of axis `{name}` against its reference `"
                     f"{grid.axis(name).reference}` on each backend it varies on, the other eval axes at their "
                     f"references: {primary}, mean [95% seed-clustered bootstrap CI] over seeds x episodes.\n\n"
                     + analyses.axis_effects(grid, cells, records, name))
    if grid.report.matrix:
        from mjswarm.ablate.matrix import ladder

        parts.append("## The fidelity ladder\n\n" + ladder(grid, cells, records, out / "ladder.png"))
        images.append("ladder.png")
    if grid.report.learner_axis:
        parts.append(
            f"## Learner settings\n\nEach value of axis `{grid.report.learner_axis}` changes the learner (see the grid "
            f"file). Evaluation {scenario.short}: mean [95% seed-clustered bootstrap CI] over seeds x episodes; "
            f"training {scenario.short}: the stochastic policy's finished episodes, a 10-iteration trailing mean, "
            "averaged over seeds; "
            "throughput and wall seconds are those of the training loop (collection + updates).\n\n"
            + analyses.learner_table(grid, cells, records))
    if grid.report.scalability_axis:
        for path in plots.plot_scalability(grid, cells, records, out):
            images.append(path.name)
        parts.append("## Scalability\n\nBox plots over seeds x episodes per value of "
                     f"`{grid.report.scalability_axis}`: " + ", ".join(f"`{p}`" for p in images if "scal" in p) + ".")
    parts.append("## Evaluations\n\nMean [95% seed-clustered bootstrap CI] over seeds x episodes.\n\n"
                 + analyses.evaluation_table(grid, cells, records))
    parts.append("## Trainings\n\n" + analyses.training_table(grid, cells, records))
    parts.append("## Plots\n\n" + "\n".join(f"![{p}]({p})" for p in images))
    parts.append("Per-cell rows: `results.csv`; per-episode rows: `episodes.csv`; raw records: `cells/`.")
    path = out / "report.md"
    path.write_text("\n\n".join(p for p in parts if p) + "\n")
    return path
