"""The fidelity ladder: policies trained on every rung (a train axis) evaluated on every rung (an eval axis
with the same value names, in ladder order), and what each step up the ladder costs.

``report.matrix: {rows: TRAIN_AXIS, cols: EVAL_AXIS[, compare: [[ROW_A, ROW_B], ...]]}`` adds these tables
and ``ladder.png``: the rung x rung matrix of the primary metric; each policy's transfer gap (evaluated on
another rung minus on its own); where the train axis fine-tunes (``init_from``), what fine-tuning on a rung
wins back over the policy it started from; for each ``compare`` pair, policy A minus policy B on every rung
beside the wall time of each one's training; and each step up the ladder (rung k-1 -> k, the physical effect
rung k adds) ranked by what it costs the policies, with seed-clustered bootstrap intervals throughout.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mjswarm.ablate.cells import Cell  # noqa: E402
from mjswarm.ablate.grid import GridSpec  # noqa: E402
from mjswarm.ablate.stats import estimate, gap  # noqa: E402
from mjswarm.ablate.tables import samples, scenario_of, select, training_wall_s  # noqa: E402

Records = dict[str, dict[str, Any]]


def _md(header: list[str], rows: list[list[str]]) -> str:
    from mjswarm.ablate.analyses import md_table

    return md_table(header, rows)


def ladder(grid: GridSpec, cells: list[Cell], records: Records, png: Path) -> str:
    """The report section (markdown) of ``grid.report.matrix``; writes the heatmap to ``png``."""
    spec = grid.report.matrix
    rows, cols = grid.axis(spec["rows"]), grid.axis(spec["cols"])
    scenario = scenario_of(cells)
    metric, label = scenario.primary, scenario.label(scenario.primary)

    def ev(trained: str, on: str) -> Any:
        return samples(select(cells, "eval", **{rows.name: trained, cols.name: on}), records, metric)

    def name(r: str) -> str:  # a fine-tuned rung says where it started
        start = rows.init_from.get(r)
        return f"trained on {r}" if start is None else f"{name(start)}, fine-tuned on {r}"

    values = np.full((len(rows.values), len(cols.values)), np.nan)
    table = []
    for i, r in enumerate(rows.values):
        line = [name(r)]
        for j, c in enumerate(cols.values):
            est = estimate(ev(r, c))
            values[i, j] = est.mean
            line.append(est.fmt())
        table.append(line)
    parts = [f"{label}, mean [95% CI] over seeds and episodes\n\n"
             + _md(["", *(f"on {c}" for c in cols.values)], table)]

    shared = [r for r in rows.values if r in cols.values]
    gaps = [[name(r), *(gap(ev(r, c), ev(r, r)).fmt() if c != r else "-" for c in cols.values)]
            for r in shared]
    if gaps:
        parts.append(f"Transfer gap: {label} on the column's rung minus on the policy's own rung\n\n"
                     + _md(["", *(f"on {c}" for c in cols.values)], gaps))
    tuned = [[f"on {r}", estimate(ev(start, r)).fmt(), estimate(ev(r, r)).fmt(), gap(ev(r, r), ev(start, r)).fmt()]
             for r, start in rows.init_from.items() if r in cols.values]
    if tuned:
        parts.append(f"What fine-tuning on a rung wins back: {label} of the policy it started from and of the "
                     "fine-tuned one, both on that rung\n\n"
                     + _md(["rung", "before fine-tuning", "fine-tuned", "fine-tuned - before"], tuned))

    pairs = spec.get("compare") or []
    if pairs:
        compared = [[f"{name(a)} - {name(b)}", *(gap(ev(a, c), ev(b, c)).fmt() for c in cols.values),
                     f"{_minutes(cells, records, rows, a)} / {_minutes(cells, records, rows, b)}"] for a, b in pairs]
        parts.append(f"Policy against policy: {label} of the first minus the second, each on the column's rung; "
                     "the last column is the wall time of one training (mean over seeds), including the training "
                     "a fine-tuning started from\n\n"
                     + _md(["", *(f"on {c}" for c in cols.values), "training min (first / second)"], compared))

    steps = []
    order = list(cols.values)
    for k in range(1, len(order)):
        lower, upper = order[k - 1], order[k]
        per_policy = [gap(ev(r, upper), ev(r, lower)) for r in rows.values]
        finite = [g.mean for g in per_policy if np.isfinite(g.mean)]
        own = (gap(ev(upper, upper), ev(lower, lower)).fmt()
               if upper in rows.values and lower in rows.values else "n/a")
        steps.append((float(np.mean(finite)) if finite else float("nan"),
                      [f"{lower} -> {upper}", *(g.fmt() for g in per_policy), own]))
    if steps:
        ranked = sorted(steps, key=lambda s: s[0] if np.isfinite(s[0]) else np.inf)
        parts.append(
            f"Each step up the ladder, ranked by its mean change in {label} over the policies (most costly first): "
            "the same policy evaluated on the upper rung minus the lower one; the last column compares the "
            "policies trained on each of the two rungs, each on its own\n\n"
            + _md(["step", *(name(r) for r in rows.values), "own-rung policies"], [s[1] for s in ranked]))
    _plot(values, [name(r) for r in rows.values], list(cols.values), label, png)
    return "\n\n".join(parts)


def _minutes(cells: list[Cell], records: Records, rows: Any, value: str) -> str:
    """Minutes of wall time of one training of ``value`` (mean over its finished seeds), and of the training its
    fine-tuning started from, recursively; 'n/a' before every one of them finished."""
    total = _wall_s(cells, records, rows, value)
    return "n/a" if total is None else f"{total / 60.0:.1f}"


def _wall_s(cells: list[Cell], records: Records, rows: Any, value: str) -> float | None:
    walls = [training_wall_s(records[c.id]) for c in select(cells, "train", **{rows.name: value})
             if records.get(c.id, {}).get("status") == "ok" and "wall_s" in records[c.id]]
    if not walls:
        return None
    start = rows.init_from.get(value)
    before = 0.0 if start is None else _wall_s(cells, records, rows, start)
    return None if before is None else float(np.mean(walls)) + before


def _plot(values: np.ndarray, rows: list[str], cols: list[str], label: str, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(1.6 * len(cols) + 2.2, 1.0 * len(rows) + 1.6))
    ax.imshow(values, cmap="viridis")
    for (i, j), v in np.ndenumerate(values):
        ax.text(j, i, "n/a" if np.isnan(v) else f"{v:.1f}", ha="center", va="center", color="w")
    ax.set_xticks(range(len(cols)), [f"on {c}" for c in cols], rotation=20)
    ax.set_yticks(range(len(rows)), rows)
    ax.set_title(f"{label}: trained on a rung x evaluated on a rung", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
