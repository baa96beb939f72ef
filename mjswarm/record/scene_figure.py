"""The thesis's LIDAR figure: the scene, every rover's path, and one rover's beams per channel."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402

CHANNEL_COLOURS = {"agents": "tab:blue", "targets": "tab:green", "obstacles": "tab:red"}


def draw_lidar_scene(record: dict, rover: int, out: str | Path) -> None:
    """Draw an ``mjswarm-inspect`` record: rocks, remaining targets, paths, and ``rover``'s beams."""
    lay, params = record["layout"], record["params"]
    last = record["steps"][-1] if record["steps"] else record["reset"]
    w, h = lay["map_size"]
    fig, ax = plt.subplots(figsize=(6, 6), dpi=120)
    for x0, y0, x1, y1 in lay["obstacles"]:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.45"))
    remaining = last["targets_remaining"]
    if remaining:
        t = np.asarray(lay["targets"])[remaining]
        ax.scatter(t[:, 0], t[:, 1], s=6, c="tab:green", label="targets")
    path = np.array([record["reset"]["positions"]] + [s["positions"] for s in record["steps"]])  # [T+1, N, 2]
    colours = plt.cm.tab10(np.arange(path.shape[1]) % 10)
    for i in range(path.shape[1]):
        ax.plot(path[:, i, 0], path[:, i, 1], color=colours[i], lw=1)
        ax.add_patch(Circle(path[-1, i], params["rover_radius"], fill=True, color=colours[i], zorder=5))
    beams, rng = params["lidar_beams"], params["lidar_range"]
    readings = np.asarray(last["lidar"][rover]).reshape(3, beams)
    angles = 2 * np.pi * np.arange(beams) / beams
    origin = path[-1, rover]
    for ch, (name, colour) in enumerate(CHANNEL_COLOURS.items()):
        hit = readings[ch] < 1.0
        ends = origin + (readings[ch] * rng)[:, None] * np.stack([np.cos(angles), np.sin(angles)], -1)
        for k in np.flatnonzero(~hit if ch == 2 else np.zeros(beams, bool)):
            ax.plot(*zip(origin, ends[k]), color="0.8", lw=0.5)
        for k in np.flatnonzero(hit):
            ax.plot(*zip(origin, ends[k]), color=colour, lw=0.8)
        ax.scatter(ends[hit, 0], ends[hit, 1], s=8, color=colour, label=f"{name} hits")
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    ax.set_title(f"{len(record['steps'])} steps; LIDAR of rover {rover}")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
