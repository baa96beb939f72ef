"""The report's PNGs (matplotlib, Agg): targets per group, transfer matrix, scalability boxes, curves."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mjswarm.ablate.cells import Cell  # noqa: E402
from mjswarm.ablate.grid import GridSpec  # noqa: E402
from mjswarm.ablate.stats import estimate  # noqa: E402
from mjswarm.ablate.tables import eval_key_names, groups, samples, scenario_of, train_key_names  # noqa: E402
from mjswarm.scenarios import Scenario  # noqa: E402

Records = dict[str, dict[str, Any]]


def scale_metrics(scenario: type[Scenario]) -> dict[str, str]:
    """The scalability plots' metrics and their axis labels: the primary metric and the collisions."""
    return {scenario.primary: scenario.label(scenario.primary), "agent_collisions": "agent-agent collisions",
            "obstacle_collisions": "obstacle collisions"}


def _name(key: tuple[str, ...]) -> str:
    return " ".join(k for k in key if k)


def plot_targets(grid: GridSpec, cells: list[Cell], records: Records, path: Path) -> None:
    """The primary metric per evaluation setting (bars with 95% CIs)."""
    scenario = scenario_of(cells)
    label = scenario.label(scenario.primary)
    data = groups([c for c in cells if c.kind == "eval"], eval_key_names(grid))
    labels, means, lo, hi = [], [], [], []
    for key, members in data.items():
        est = estimate(samples(members, records, scenario.primary))
        labels.append(_name(key))
        means.append(est.mean)
        lo.append(est.mean - est.lo if np.isfinite(est.lo) else 0.0)
        hi.append(est.hi - est.mean if np.isfinite(est.hi) else 0.0)
    fig, ax = plt.subplots(figsize=(max(6, 0.45 * len(labels) + 2), 4.5))
    x = np.arange(len(labels))
    ax.bar(x, np.nan_to_num(means), yerr=[lo, hi], capsize=3, color="tab:blue")
    ax.set_xticks(x, labels, rotation=70, ha="right", fontsize=7)
    ax.set_ylabel(f"{label} (mean, 95% CI)")
    ax.set_title(f"{grid.name}: {label} per evaluation setting")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_transfer(grid: GridSpec, data: list[dict[str, Any]], trained: list[str], path: Path,
                  label: str = "targets explored") -> None:
    """Train backend x eval backend of ``transfer``'s data (the primary metric, called ``label``); ``trained``:
    the rows, ``analyses.train_backends_of``."""
    families = list(dict.fromkeys(d["family"] for d in data))
    fig, axes = plt.subplots(1, len(families), figsize=(3.6 * len(families) + 0.5, 3.4), squeeze=False)
    for ax, fam in zip(axes[0], families, strict=True):
        m = np.full((len(trained), len(grid.eval_backends)), np.nan)
        for d in data:
            if d["family"] == fam:
                m[trained.index(d["train"]), grid.eval_backends.index(d["eval"])] = d["value"]
        ax.imshow(m, cmap="viridis")
        for (i, j), v in np.ndenumerate(m):
            ax.text(j, i, "n/a" if np.isnan(v) else f"{v:.1f}", ha="center", va="center", color="w")
        ax.set_xticks(range(len(grid.eval_backends)), [f"eval {b}" for b in grid.eval_backends])
        ax.set_yticks(range(len(trained)), [f"train {b}" for b in trained])
        ax.set_title(fam, fontsize=8)
    fig.suptitle(f"{label}: train backend x eval backend")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_scalability(grid: GridSpec, cells: list[Cell], records: Records, out: Path) -> list[Path]:
    """One PNG per metric: rows = trained policy families, columns = eval backends, a box per swarm size."""
    axis = grid.axis(grid.report.scalability_axis)
    families = groups([c for c in cells if c.kind == "eval"], train_key_names(grid))
    paths = []
    for metric, title in scale_metrics(scenario_of(cells)).items():
        fig, axes = plt.subplots(len(families), len(grid.eval_backends), squeeze=False,
                                 figsize=(5.5 * len(grid.eval_backends), 3.2 * len(families)))
        for i, (fam, members) in enumerate(families.items()):
            for j, backend in enumerate(grid.eval_backends):
                ax = axes[i, j]
                boxes = []
                for value in axis.values:
                    sel = [c for c in members if c.labels["eval_backend"] == backend and c.labels[axis.name] == value]
                    boxes.append([x for v in samples(sel, records, metric).values() for x in v])
                ax.boxplot([b if b else [np.nan] for b in boxes], tick_labels=list(axis.values))
                ax.set_title(f"{_name(fam)} on {backend}", fontsize=9)
                ax.set_xlabel(axis.name)
                ax.set_ylabel(title)
                ax.tick_params(axis="x", labelsize=7)
        fig.tight_layout()
        path = out / f"scalability_{metric}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def seed_curve(curve: list[dict[str, Any]], x_key: str, window: int = 10,
               metric: str = "targets_explored") -> tuple[np.ndarray, np.ndarray]:
    """(x, training ``metric``: the scenario's primary) of one training, a trailing mean over ``window`` logged
    iterations; iterations without a finished episode are skipped."""
    pts = [(float(r[x_key]), float(r[metric])) for r in curve
           if r.get(x_key) not in ("", None) and r.get(metric) not in ("", None)]
    if not pts:
        return np.zeros(0), np.zeros(0)
    x, y = np.array(pts).T
    total = np.concatenate([[0.0], np.cumsum(y)])
    start = np.maximum(np.arange(len(y)) + 1 - window, 0)
    return x, (total[1:] - total[start]) / (np.arange(len(y)) + 1 - start)


def _with_wall(result: dict[str, Any]) -> tuple[list[dict[str, Any]], bool]:
    """The training curve with a wall_s per row; rows of older records without one get the run's mean rate
    (returned flag: True when interpolated)."""
    curve = result.get("curve", [])
    if all(r.get("wall_s") not in ("", None) for r in curve) or not result.get("train_wall_s"):
        return curve, False
    rate = result["train_wall_s"] / result["samples"]
    return [{**r, "wall_s": float(r["samples"]) * rate} for r in curve], True


def lineage_offset(cell: Cell, by_id: dict[str, Cell], records: Records) -> tuple[float, float]:
    """(agent-samples, wall seconds) where a fine-tuning's curve starts: where its parent's curve, itself
    continued (``continued_curve``), ended; (0, 0) for a fresh training."""
    parent = by_id.get(cell.depends) if cell.depends else None
    if parent is None or records.get(parent.id, {}).get("status") != "ok":
        return 0.0, 0.0
    curve, _ = continued_curve(parent, by_id, records)
    result = records[parent.id]["result"]
    if not curve:
        return float(result.get("samples", 0.0)), float(result.get("train_wall_s", 0.0))
    return float(curve[-1]["samples"]), float(curve[-1]["wall_s"])


def continued_curve(cell: Cell, by_id: dict[str, Cell], records: Records) -> tuple[list[dict[str, Any]], bool]:
    """A training's curve (``_with_wall``) with its samples and wall seconds counted from the start of its
    chain of fine-tunings (``lineage_offset``)."""
    curve, guessed = _with_wall(records[cell.id]["result"])
    shift = dict(zip(("samples", "wall_s"), lineage_offset(cell, by_id, records), strict=True))
    if any(shift.values()):
        curve = [{**r, **{k: float(r[k]) + v for k, v in shift.items() if r.get(k) not in ("", None)}} for r in curve]
    return curve, guessed


def plot_curves(grid: GridSpec, cells: list[Cell], records: Records, path: Path) -> bool:
    """Training curves of the primary metric against agent-samples and against training wall seconds:
    per training family the mean over seeds (each smoothed over 10 iterations), with a band of +- 1 std. A
    fine-tuning's curve starts where its parent's ended (``lineage_offset``), so a continued run reads as one."""
    scenario = scenario_of(cells)
    by_id = {c.id: c for c in cells}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    drawn = interpolated = False
    families = groups([c for c in cells if c.kind == "train"], train_key_names(grid))
    colors = plt.get_cmap("tab20" if len(families) > 10 else "tab10")
    for n, (key, members) in enumerate(families.items()):
        curves = []
        for cell in (c for c in members if records.get(c.id, {}).get("status") == "ok"):
            curve, guessed = continued_curve(cell, by_id, records)
            interpolated |= guessed
            if curve:
                curves.append(curve)
        if not curves:
            continue
        for ax, x_key in zip(axes, ("samples", "wall_s"), strict=True):
            runs = [seed_curve(c, x_key, metric=scenario.primary) for c in curves]
            runs = [(x, y) for x, y in runs if len(x) > 1]
            if not runs:
                continue
            grid_x = np.linspace(max(x[0] for x, _ in runs), min(x[-1] for x, _ in runs), 200)
            ys = np.stack([np.interp(grid_x, x, y) for x, y in runs])
            mean, std = ys.mean(axis=0), ys.std(axis=0)
            color = colors(n % colors.N)
            ax.plot(grid_x, mean, lw=1.3, color=color, label=f"{_name(key)} ({len(runs)} seeds)")
            ax.fill_between(grid_x, mean - std, mean + std, alpha=0.2, color=color)
            drawn = True
    wall = "training wall seconds (one core per run" + ("; from each run's mean rate)" if interpolated else ")")
    for ax, xlabel in zip(axes, ("agent-samples", wall), strict=True):
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"training {scenario.label(scenario.primary)} (finished episodes)")
        ax.grid(alpha=0.3)
    if drawn and len(families) <= 20:
        axes[0].legend(fontsize=6, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return drawn
