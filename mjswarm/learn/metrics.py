"""metrics.csv, the one training log: its columns and the writers (the one reader, which the plots share:
``mjswarm/metrics_csv.py``).

One row per iteration, ``iteration`` counting from 1; empty cells are NaN (episode metrics of an
iteration in which no episode finished).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

from mjswarm.atomic import atomic_write_text
from mjswarm.scenarios import scenario_type

__all__ = ["append_row", "metric_columns", "write_rows"]


def metric_columns(scenario: str, update_stats: tuple[str, ...]) -> tuple[str, ...]:
    """The columns of metrics.csv for a run of ``scenario`` by a learner that reports ``update_stats``
    (``Learner.update_stats``): the scenario's primary metric follows the return, the learner's stats follow
    the episode metrics."""
    return ("iteration", "samples", "env_steps", "episodes", "return", scenario_type(scenario).primary,
            "agent_collisions", "obstacle_collisions", "episode_length", "physics_resets", "worker_restarts",
            *update_stats,
            "samples_per_s", "iter_s", "wall_s")


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def write_rows(path: Path, rows: list[dict[str, str]], columns: tuple[str, ...]) -> None:
    """metrics.csv rewritten atomically (a temporary file renamed into place) and synced to the disk."""
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, text.getvalue(), hidden=False, fsync=True, newline="")


def append_row(path: Path, row: dict[str, Any], columns: tuple[str, ...]) -> None:
    """One iteration's row appended (floats to 6 significant digits, NaN as an empty cell)."""
    with open(path, "a", newline="") as f:
        csv.DictWriter(f, fieldnames=columns).writerow({k: _fmt(v) for k, v in row.items()})
