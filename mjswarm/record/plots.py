"""Figures with matplotlib (Agg backend): learning curves, trajectory traces, time-step strips,
evaluation box plots and the LIDAR scene, in the thesis's style."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

from mjswarm.metrics_csv import read_columns  # noqa: E402
from mjswarm.scenarios import scenario_type  # noqa: E402


def plot_learning_curve(
    metrics_csv: str | Path,
    out_png: str | Path,
    title: str | None = None,
    keys: Sequence[str] | None = None,
    scenario: str = "exploration",
) -> Path:
    """One panel per metric against agent-samples (default: the scenario's primary metric, return, critic loss and
    explained variance)."""
    keys = keys or (scenario_type(scenario).primary, "return", "critic_loss", "explained_variance")
    m = read_columns(metrics_csv)
    fig, axes = plt.subplots(1, len(keys), figsize=(4 * len(keys), 3.2))
    axes = np.atleast_1d(axes)
    for ax, key in zip(axes, keys, strict=True):
        if m and key in m:
            ok = np.isfinite(m[key])  # episode metrics are empty in iterations where no episode finished
            ax.plot(m["samples"][ok], m[key][ok], lw=1.2)
        ax.set_xlabel("agent-samples")
        ax.set_title(key.replace("_", " "))
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return Path(out_png)


CHANNEL_COLOURS = {"agents": "tab:blue", "targets": "tab:green", "obstacles": "tab:red"}


def plot_episode(record, out_png: str | Path, title: str | None = None, beams_of: int | None = None) -> Path:
    """The one episode figure (a ``record.episode.EpisodeRecord``): rocks, targets (collected ones hollow), one
    colour per rover with its start triangle, path and end disc, and with ``beams_of`` that rover's LIDAR beams
    at the last step. Used for the trace of ``mjswarm-eval`` / training and the ``mjswarm-inspect`` figure."""
    w, h = record.layout.map_size
    fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
    for x0, y0, x1, y1 in record.layout.obstacles:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.35", zorder=1))
    t = record.layout.targets
    if len(t):
        c = record.collected
        ax.scatter(t[~c, 0], t[~c, 1], s=10, c="tab:green", marker="o", zorder=2, label="target")
        ax.scatter(t[c, 0], t[c, 1], s=10, facecolors="none", edgecolors="tab:green", zorder=2, label="explored")
    radius = float(record.params.get("rover_radius", 1.05))
    colours = plt.get_cmap("tab10")(np.arange(record.num_agents) % 10)
    for i in range(record.num_agents):
        p = record.positions[:, i]
        ax.plot(p[:, 0], p[:, 1], "-", color=colours[i], lw=1.2, zorder=3)
        ax.plot(p[0, 0], p[0, 1], "^", color=colours[i], ms=8, mec="k", zorder=4)
        ax.add_patch(Circle(p[-1], radius, color=colours[i], ec="k", zorder=4))
    if beams_of is not None:
        _draw_beams(ax, record, beams_of)
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title is None:
        headline = record.headline or f"{int(record.collected.sum())}/{len(t)} targets explored"
        title = f"{record.num_agents} rovers, {headline}"
        if beams_of is not None:
            title = f"{record.steps} steps; LIDAR of rover {beams_of}"
    ax.set_title(title)
    if beams_of is not None:
        ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png)
    plt.close(fig)
    return Path(out_png)


def _draw_beams(ax, record, rover: int) -> None:
    """``rover``'s beams at the last step, coloured by channel where they hit."""
    beams, rng = int(record.params["lidar_beams"]), float(record.params["lidar_range"])
    readings = record.lidar[-1, rover].reshape(3, beams)
    angles = 2 * np.pi * np.arange(beams) / beams
    origin = record.positions[-1, rover]
    for ch, (name, colour) in enumerate(CHANNEL_COLOURS.items()):
        hit = readings[ch] < 1.0
        ends = origin + (readings[ch] * rng)[:, None] * np.stack([np.cos(angles), np.sin(angles)], -1)
        for k in np.flatnonzero(~hit if ch == 2 else np.zeros(beams, bool)):
            ax.plot(*zip(origin, ends[k]), color="0.8", lw=0.5, zorder=5)
        for k in np.flatnonzero(hit):
            ax.plot(*zip(origin, ends[k]), color=colour, lw=0.8, zorder=5)
        ax.scatter(ends[hit, 0], ends[hit, 1], s=8, color=colour, label=f"{name} hits", zorder=6)


def strip_steps(steps: int, panels: int = 5) -> list[int]:
    """``panels`` evenly spaced steps from 0 to ``steps`` (fewer when the episode is short)."""
    return sorted({int(round(v)) for v in np.linspace(0, steps, max(1, min(panels, steps + 1)))})


def plot_time_strip(record, out_png: str | Path, steps: Sequence[int] | None = None, panels: int = 5,
                    title: str | None = None) -> Path:
    """A row of panels at increasing steps: rocks, the targets still there (found ones disappear),
    each rover's path so far and its disc. ``record`` is a ``record.episode.EpisodeRecord``."""
    steps = list(steps) if steps is not None else strip_steps(record.steps, panels)
    if not steps or min(steps) < 0 or max(steps) > record.steps:
        raise ValueError(f"strip steps must lie in [0, {record.steps}], got {steps}")
    w, h = record.layout.map_size
    radius = float(record.params.get("rover_radius", 1.05))
    fig, axes = plt.subplots(1, len(steps), figsize=(3.2 * len(steps), 3.5), squeeze=False)
    colours = plt.get_cmap("tab10")(np.arange(record.num_agents) % 10)
    targets = record.layout.targets
    for ax, t in zip(axes[0], steps):
        for x0, y0, x1, y1 in record.layout.obstacles:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.35", zorder=1))
        live = targets[record.alive[t]]
        ax.scatter(live[:, 0], live[:, 1], s=4, c="tab:green", zorder=2)
        path = record.positions[: t + 1]
        for i in range(record.num_agents):
            ax.plot(path[:, i, 0], path[:, i, 1], color=colours[i], lw=0.9, zorder=3)
            ax.add_patch(Circle(path[-1, i], radius, color=colours[i], zorder=4))
        ax.set_xlim(0, w)
        ax.set_ylim(0, h)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"step {t}: {record.found_by(t)}/{record.total_targets} found", fontsize=9)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return Path(out_png)


def plot_eval_boxes(groups: dict[str, Sequence[float]], out_png: str | Path, ylabel: str,
                    title: str | None = None, xlabel: str | None = None) -> Path:
    """Box plot of evaluation results per group (e.g. targets explored per swarm size, Figs. 17-19)."""
    labels = list(groups)
    fig, ax = plt.subplots(figsize=(max(4.0, 0.8 * len(labels) + 2), 3.6))
    ax.boxplot([np.asarray(groups[k], dtype=float) for k in labels], tick_labels=labels)
    ax.set_ylabel(ylabel)
    if xlabel:
        ax.set_xlabel(xlabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return Path(out_png)
