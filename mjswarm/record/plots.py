"""Figures with matplotlib (Agg backend): learning curves and trajectory traces in the thesis's style."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402


def read_metrics(path: str | Path) -> dict[str, np.ndarray]:
    """metrics.csv as columns of floats (empty cells become NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    out = {}
    for key in rows[0]:
        out[key] = np.array([float(r[key]) if r[key] not in ("", None) else np.nan for r in rows])
    return out


def plot_learning_curve(
    metrics_csv: str | Path,
    out_png: str | Path,
    title: str | None = None,
    keys: Sequence[str] = ("targets_explored", "return", "critic_loss", "explained_variance"),
) -> Path:
    """One panel per metric against agent-samples."""
    m = read_metrics(metrics_csv)
    fig, axes = plt.subplots(1, len(keys), figsize=(4 * len(keys), 3.2))
    axes = np.atleast_1d(axes)
    for ax, key in zip(axes, keys, strict=True):
        if m and key in m:
            ax.plot(m["samples"], m[key], lw=1.2)
        ax.set_xlabel("agent-samples")
        ax.set_title(key.replace("_", " "))
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return Path(out_png)


def plot_curves(
    curves: dict[str, list[tuple[np.ndarray, np.ndarray]]], out_png: str | Path, ylabel: str, title: str | None = None
) -> Path:
    """Mean +- std band over seeds for each label; curves[label] = [(x, y) per seed]."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, runs in curves.items():
        n = min(len(x) for x, _ in runs)
        x = runs[0][0][:n]
        ys = np.stack([y[:n] for _, y in runs])
        mean, std = np.nanmean(ys, 0), np.nanstd(ys, 0)
        ax.plot(x, mean, label=f"{label} ({len(runs)} seeds)")
        ax.fill_between(x, mean - std, mean + std, alpha=0.25)
    ax.set_xlabel("agent-samples")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return Path(out_png)


def plot_trajectories(traj, out_png: str | Path, title: str | None = None) -> Path:
    """Trajectory trace: rocks, targets (collected ones hollow), one colour per rover,
    start triangles and end circles. ``traj`` is a ``learn.evaluate.Trajectory``."""
    w, h = traj.map_size
    fig, ax = plt.subplots(figsize=(6, 6))
    for x0, y0, x1, y1 in traj.obstacles:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.35", zorder=1))
    t = traj.targets
    if len(t):
        c = traj.collected
        ax.scatter(t[~c, 0], t[~c, 1], s=10, c="tab:green", marker="o", zorder=2, label="target")
        ax.scatter(t[c, 0], t[c, 1], s=10, facecolors="none", edgecolors="tab:green", zorder=2, label="explored")
    cmap = plt.get_cmap("tab10")
    n = traj.positions.shape[1]
    for i in range(n):
        p = traj.positions[:, i]
        col = cmap(i % 10)
        ax.plot(p[:, 0], p[:, 1], "-", color=col, lw=1.2, zorder=3)
        ax.plot(p[0, 0], p[0, 1], "^", color=col, ms=8, mec="k", zorder=4)
        ax.plot(p[-1, 0], p[-1, 1], "o", color=col, ms=7, mec="k", zorder=4)
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"{n} rovers, {int(traj.collected.sum())}/{len(t)} targets explored")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return Path(out_png)
