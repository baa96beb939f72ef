"""metrics.csv, the one training log: its columns, the one reader and the writers.

One row per iteration, ``iteration`` counting from 1; empty cells are NaN (episode metrics of an
iteration in which no episode finished). Readers: resume (rows up to the checkpoint), the learning
curve (columns of floats) and the ablation records (all rows).
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from mjswarm.scenarios import scenario_type

UPDATE_STATS = ("actor_loss", "critic_loss", "approx_kl", "clip_frac", "explained_variance", "action_std", "actor_lr")
"""What ``PPO.update`` reports that metrics.csv keeps."""


def metric_columns(scenario: str) -> tuple[str, ...]:
    """The columns of metrics.csv for a run of ``scenario``: its primary metric follows the return."""
    return ("iteration", "samples", "env_steps", "episodes", "return", scenario_type(scenario).primary,
            "agent_collisions", "obstacle_collisions", "episode_length", "physics_resets", "worker_restarts",
            *UPDATE_STATS,
            "samples_per_s", "iter_s", "wall_s")


METRIC_COLUMNS = metric_columns("exploration")
"""metrics.csv's columns for the thesis task."""


def read_rows(path: str | Path, upto: int | None = None) -> list[dict[str, str]]:
    """Rows 1..upto (all without ``upto``) of metrics.csv, as strings; a row cut short by a kill, or out of
    sequence, and anything after it, is dropped. A missing file has no rows."""
    path = Path(path)
    if not path.is_file():
        return []
    rows: list[dict[str, str]] = []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if None in row.values() or row.get("iteration") != str(len(rows) + 1):
                break
            if upto is not None and len(rows) >= upto:
                break
            rows.append(row)
    return rows


def read_columns(path: str | Path) -> dict[str, np.ndarray]:
    """metrics.csv as columns of floats (empty cells become NaN); ``{}`` without rows."""
    rows = read_rows(path)
    if not rows:
        return {}
    return {key: np.array([float(r[key]) if r[key] not in ("", None) else np.nan for r in rows]) for key in rows[0]}


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def write_rows(path: Path, rows: list[dict[str, str]], columns: tuple[str, ...]) -> None:
    """metrics.csv rewritten atomically (a temporary file renamed into place)."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(rows)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise


def append_row(path: Path, row: dict[str, Any], columns: tuple[str, ...]) -> None:
    """One iteration's row appended (floats to 6 significant digits, NaN as an empty cell)."""
    with open(path, "a", newline="") as f:
        csv.DictWriter(f, fieldnames=columns).writerow({k: _fmt(v) for k, v in row.items()})
