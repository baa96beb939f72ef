"""Reading metrics.csv, the one training log (its columns and writers: ``mjswarm/learn/metrics.py``).

One row per iteration, ``iteration`` counting from 1; empty cells are NaN (episode metrics of an
iteration in which no episode finished). Readers: resume (rows up to the checkpoint), the learning
curve (columns of floats) and the ablation records (all rows). A leaf below the trainer and the plots.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np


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
