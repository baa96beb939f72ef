"""The report's analyses as markdown: per-cell tables, transfer matrix, knob ranking, thesis table."""

from __future__ import annotations

from typing import Any

import numpy as np

from mjswarm.ablate.cells import Cell
from mjswarm.ablate.grid import GridSpec
from mjswarm.ablate.stats import estimate, gap
from mjswarm.ablate.tables import (
    eval_key_names,
    groups,
    samples,
    scenario_of,
    select,
    train_key_names,
    training_wall_s,
)
from mjswarm.scenarios import Scenario

Records = dict[str, dict[str, Any]]


def gap_metrics(scenario: type[Scenario]) -> tuple[str, ...]:
    """What the evaluation and transfer tables compare: the scenario's primary metric and the collisions."""
    return (scenario.primary, "agent_collisions", "obstacle_collisions")


def md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def evaluation_table(grid: GridSpec, cells: list[Cell], records: Records) -> str:
    names = eval_key_names(grid)
    scenario = scenario_of(cells)
    rows = []
    for key, members in groups([c for c in cells if c.kind == "eval"], names).items():
        ok = [c for c in members if records.get(c.id, {}).get("status") == "ok"]
        est = [estimate(samples(ok, records, m)) for m in gap_metrics(scenario)]
        n = est[0].n
        rows.append([*key, f"{len(ok)}/{len(members)}", str(n), *(e.fmt() for e in est)])
    header = [*names, "seeds ok", "episodes", scenario.label(scenario.primary), "agent-agent collisions",
              "obstacle collisions"]
    return md_table(header, rows)


def last_two_tenths(curve: list[dict[str, Any]], metric: str) -> tuple[float, float] | None:
    """``metric``'s mean over the last tenth of a training's iterations and over the tenth before it (None for a
    curve under 20 iterations with the metric). Iterations hold equal numbers of samples, so these are also
    tenths of the samples."""
    vals = [float(r[metric]) for r in curve if r.get(metric) not in (None, "")]
    vals = [v for v in vals if np.isfinite(v)]
    n = len(vals) // 10
    if n < 2:
        return None
    return float(np.mean(vals[-n:])), float(np.mean(vals[-2 * n : -n]))


def last_tenth_change(curve: list[dict[str, Any]], metric: str) -> float | None:
    """How much ``metric`` moved at the end of a training: the last tenth's mean minus the tenth before
    (``last_two_tenths``). Near zero: the curve had flattened."""
    tenths = last_two_tenths(curve, metric)
    return None if tenths is None else tenths[0] - tenths[1]


def training_table(grid: GridSpec, cells: list[Cell], records: Records) -> str:
    names = train_key_names(grid)
    scenario = scenario_of(cells)
    rows = []
    for key, members in groups([c for c in cells if c.kind == "train"], names).items():
        ok = [records[c.id] for c in members if records.get(c.id, {}).get("status") == "ok"]

        def col(metric: str, ok: list[dict[str, Any]] = ok) -> str:
            vals = [r["result"]["final"].get(metric) for r in ok]
            vals = [v for v in vals if v is not None and np.isfinite(v)]
            if not vals:
                return "n/a"
            return f"{np.mean(vals):.1f}" + (f" +- {np.std(vals, ddof=1):.1f}" if len(vals) > 1 else "")

        changes = [last_tenth_change(r["result"].get("curve", []), scenario.primary) for r in ok]
        changes = [c for c in changes if c is not None]
        change = "n/a" if not changes else f"{np.mean(changes):+.1f}" + (
            f" ({min(changes):+.1f} to {max(changes):+.1f})" if len(changes) > 1 else "")
        samples_ = sorted({r["result"]["samples"] for r in ok})
        wall = [training_wall_s(r) for r in ok]
        rows.append([*key, f"{len(ok)}/{len(members)}", ",".join(str(s) for s in samples_) or "n/a",
                     col("return"), col(scenario.primary), change, f"{np.mean(wall):.0f}" if wall else "n/a"])
    header = [*names, "seeds ok", "samples", "train return (last 10%)", f"train {scenario.short} (last 10%)",
              "change over the last 10% (seeds)", "wall s / seed"]
    return (f"`change over the last 10%`: the training {scenario.short} averaged over the last tenth of the "
            "iterations minus the tenth before, the mean over seeds (their range): near zero, the learning curve "
            "had flattened at this budget.\n\n" + md_table(header, rows))


def _trained(cells: list[Cell], backend: str, fam: dict[str, str]) -> bool:
    """Whether the grid trains this policy family on ``backend`` (``exclude`` may drop some)."""
    return bool(select(cells, "train", train_backend=backend, **fam))


def _eval_cells(cells: list[Cell], train: dict[str, str], backend: str, settings: dict[str, str]) -> list[Cell]:
    return select(cells, "eval", **train, eval_backend=backend, **settings)


def _reference(grid: GridSpec, backend: str, chosen: dict[str, str] | None = None) -> dict[str, str]:
    """Eval-axis values at their reference, except ``chosen`` ones where the axis varies on ``backend``."""
    out = {}
    for axis in grid.axes:
        if axis.stage != "eval":
            continue
        varies = axis.backends is None or backend in axis.backends
        out[axis.name] = (chosen or {}).get(axis.name, axis.reference) if varies else axis.reference
    return out


def train_backends_of(grid: GridSpec, cells: list[Cell]) -> list[str]:
    """The backends the trainings ran on: the grid's ``train_backends`` and any an axis value set itself (a
    fine-tuning on MuJoCo in a grid that lists only kinematic)."""
    return list(dict.fromkeys([*grid.train_backends, *(c.labels["train_backend"] for c in cells if c.kind == "train")]))


def transfer(grid: GridSpec, cells: list[Cell], records: Records) -> tuple[str, list[dict[str, Any]]]:
    """Train backend x eval backend at the reference eval settings, and the gap to same-backend evaluation."""
    names = train_key_names(grid)[1:]
    scenario = scenario_of(cells)
    primary, metrics = scenario.primary, gap_metrics(scenario)
    parts, data = [], []
    families = groups([c for c in cells if c.kind == "train"], names)
    for key in families:
        fam = dict(zip(names, key, strict=True))
        title = ", ".join(f"{k}={v}" for k, v in fam.items()) or "all"
        rows = []
        for a in train_backends_of(grid, cells):
            if not _trained(cells, a, fam):
                continue
            row = [f"trained on {a}"]
            for b in grid.eval_backends:
                ev = _eval_cells(cells, {"train_backend": a, **fam}, b, _reference(grid, b))
                est = estimate(samples(ev, records, primary))
                row.append(est.fmt())
                data.append({"family": title, "train": a, "eval": b, "value": est.mean})
            rows.append(row)
        parts.append(f"**{title}** - {scenario.label(primary)}, mean [95% CI]\n\n"
                     + md_table(["", *(f"eval on {b}" for b in grid.eval_backends)], rows))
        gap_rows = []
        for a in train_backends_of(grid, cells):
            same = _eval_cells(cells, {"train_backend": a, **fam}, a, _reference(grid, a))
            for b in grid.eval_backends:
                if b == a or a not in grid.eval_backends or not _trained(cells, a, fam):
                    continue
                other = _eval_cells(cells, {"train_backend": a, **fam}, b, _reference(grid, b))
                gaps = [gap(samples(other, records, m), samples(same, records, m)) for m in metrics]
                gap_rows.append([f"{a} -> {b}", *(g.fmt() for g in gaps)])
        if gap_rows:
            header = ["transfer", scenario.short, "agent-agent collisions", "obstacle collisions"]
            parts.append("Gap (evaluated elsewhere minus evaluated on the training backend), mean [95% CI]\n\n"
                         + md_table(header, gap_rows))
    return "\n\n".join(parts), data


def knob_ranking(grid: GridSpec, cells: list[Cell], records: Records) -> str:
    """Rank the knob axis's values by how much they shrink |sim-to-sim gap| in the primary metric."""
    axis = grid.axis(grid.report.knob_axis)
    names = train_key_names(grid)[1:]
    primary = scenario_of(cells).primary
    rows = []
    for key in groups([c for c in cells if c.kind == "train"], names):
        fam = dict(zip(names, key, strict=True))
        for a in train_backends_of(grid, cells):
            for b in grid.eval_backends:
                if b == a or a not in grid.eval_backends or not _trained(cells, a, fam):
                    continue
                train = {"train_backend": a, **fam}

                def gap_for(value: str, train: dict[str, str] = train, a: str = a, b: str = b) -> Any:
                    same = _eval_cells(cells, train, a, _reference(grid, a, {axis.name: value}))
                    other = _eval_cells(cells, train, b, _reference(grid, b, {axis.name: value}))
                    return gap(samples(other, records, primary), samples(same, records, primary))

                ref = gap_for(axis.reference)
                for value in list(axis.values)[1:]:
                    g = gap_for(value)
                    shrink = abs(ref.mean) - abs(g.mean)
                    rows.append((shrink, [", ".join(f"{k}={v}" for k, v in fam.items()) or "all", f"{a} -> {b}", value,
                                          ref.fmt(), g.fmt(), f"{shrink:+.1f}" if np.isfinite(shrink) else "n/a"]))
    rows.sort(key=lambda r: -r[0] if np.isfinite(r[0]) else np.inf)
    effects: dict[str, list[float]] = {}
    for shrink, row in rows:
        if np.isfinite(shrink):
            effects.setdefault(row[2], []).append(shrink)
    biggest = sorted(effects, key=lambda v: -np.mean(np.abs(effects[v])))[:3]
    summary = "; ".join(f"`{v}` (mean change of the absolute gap {-np.mean(effects[v]):+.1f})" for v in biggest)
    header = ["policy", "transfer", f"{axis.name} value", f"gap at {axis.reference}", "gap with value",
              "gap shrinks by (abs)"]
    table = md_table(header, [r for _, r in rows])
    if not biggest:
        return table
    return (f"{table}\n\nKnobs that move the gap most (mean absolute change over policies and directions; "
            f"+ widens, - shrinks): {summary}.")


def axis_effects(grid: GridSpec, cells: list[Cell], records: Records, name: str) -> str:
    """What each value of eval axis ``name`` does to the primary metric, per training family and eval backend:
    the evaluations with that value minus those at the axis's reference, the other eval axes at theirs."""
    axis = grid.axis(name)
    names = train_key_names(grid)[1:]
    scenario = scenario_of(cells)
    rows = []
    for key in groups([c for c in cells if c.kind == "train"], names):
        fam = dict(zip(names, key, strict=True))
        for a in train_backends_of(grid, cells):
            if not _trained(cells, a, fam):
                continue
            train = {"train_backend": a, **fam}
            for b in grid.eval_backends:
                if axis.backends is not None and b not in axis.backends:
                    continue
                ref = samples(_eval_cells(cells, train, b, _reference(grid, b)), records, scenario.primary)
                for value in list(axis.values)[1:]:
                    moved = samples(_eval_cells(cells, train, b, _reference(grid, b, {name: value})), records,
                                    scenario.primary)
                    rows.append([", ".join(f"{k}={v}" for k, v in fam.items()) or "all", f"{a} -> {b}", value,
                                 estimate(ref).fmt(), estimate(moved).fmt(), gap(moved, ref).fmt()])
    header = ["policy", "trained -> evaluated", f"{name} value", f"{scenario.short} at {axis.reference}",
              f"{scenario.short} with value", "change [95% CI]"]
    return md_table(header, rows)


def thesis_table(grid: GridSpec, cells: list[Cell], records: Records) -> str:
    scenario = scenario_of(cells)
    rows = []
    for row in grid.report.thesis:
        train = {k: v for k, v in row.match.items() if k in train_key_names(grid)}
        chosen = dict(grid.report.thesis_eval or {})
        chosen.update({k: v for k, v in row.match.items() if k not in train})
        members = [c for c in cells if c.kind == "eval" and all(c.labels.get(k) == v for k, v in train.items())]
        backends = [chosen.pop("eval_backend")] if "eval_backend" in chosen else grid.eval_backends
        for b in backends:
            ref = _reference(grid, b, chosen)
            ev = [c for c in members if c.labels["eval_backend"] == b and all(c.labels[k] == v for k, v in ref.items())]
            est = estimate(samples(ev, records, scenario.primary))
            per_seed = samples(ev, records, scenario.primary)
            seeds = " ".join(f"{np.mean(v):.0f}" for _, v in sorted(per_seed.items()))
            tr = [records[c.id] for c in select(cells, "train", **train) if records.get(c.id, {}).get("status") == "ok"]
            ret = [r["result"]["final"]["return"] for r in tr if r["result"]["final"].get("return") is not None]
            rows.append([row.label, b, f"{row.targets:g}", est.fmt(), seeds or "n/a",
                         f"{np.mean(ret):.1f}" if ret else "n/a"])
    header = ["setting", "eval backend", "thesis targets", f"ours: {scenario.short} [95% CI]", "ours per seed",
              "ours: train return (last 10%)"]
    return md_table(header, rows)


def _reach(train: dict[str, Any], level: float, metric: str) -> tuple[float, float]:
    """(agent-samples, wall seconds) at the first logged iteration whose 10-iteration mean of ``metric`` reaches
    ``level``; records without per-iteration wall times get the run's mean rate."""
    from mjswarm.ablate.plots import seed_curve

    curve = train["curve"]
    x, y = seed_curve(curve, "samples", metric=metric)
    hit = np.flatnonzero(y >= level)
    if not len(hit):
        return float("nan"), float("nan")
    sample = x[hit[0]]
    walls = [float(r["wall_s"]) for r in curve if r.get("wall_s") not in ("", None) and float(r["samples"]) >= sample]
    return float(sample), (walls[0] if walls else sample * train["train_wall_s"] / train["samples"])


def _at_fraction(curve: list[dict[str, Any]], fraction: float, metric: str) -> float:
    """Training ``metric`` (10-iteration mean) at ``fraction`` of the run's samples."""
    from mjswarm.ablate.plots import seed_curve

    x, y = seed_curve(curve, "samples", metric=metric)
    return float(np.interp(fraction * x[-1], x, y)) if len(x) else float("nan")


def learner_table(grid: GridSpec, cells: list[Cell], records: Records) -> str:
    """One row per value of the learner axis: the evaluated primary metric and its gap to the reference value, the
    training metric along the budget, throughput, and samples / wall seconds to reach the threshold."""
    axis = grid.axis(grid.report.learner_axis)
    level = grid.report.learner_threshold
    scenario = scenario_of(cells)
    primary, short = scenario.primary, scenario.short
    ref_evals = select(cells, "eval", **{axis.name: axis.reference})
    rows = []
    for value in axis.values:
        evals = select(cells, "eval", **{axis.name: value})
        trains = [records[c.id]["result"] for c in select(cells, "train", **{axis.name: value})
                  if records.get(c.id, {}).get("status") == "ok"]
        ev = estimate(samples(evals, records, primary))
        delta = gap(samples(evals, records, primary), samples(ref_evals, records, primary))
        curves = [t["curve"] for t in trains if t.get("curve")]
        fractions = [np.mean([_at_fraction(c, f, primary) for c in curves]) if curves else float("nan")
                     for f in (0.25, 0.5, 1)]
        rate = [t["samples"] / t["train_wall_s"] for t in trains if t.get("train_wall_s")]
        reach = (np.array([_reach(t, level, primary) for t in trains if t.get("curve")]) if curves
                 else np.full((1, 2), np.nan))

        def fmt(v: float, digits: int = 0) -> str:
            return f"{v:,.{digits}f}" if np.isfinite(v) else "not reached"

        all_reached = bool(curves) and np.isfinite(reach).all()
        versus = "reference" if value == axis.reference else delta.fmt()
        rows.append([
            value, f"{len(trains)}/{len(grid.seeds)}", ev.fmt(), versus,
            " / ".join(f"{v:.1f}" for v in fractions), f"{np.mean(rate):,.0f}" if rate else "n/a",
            fmt(reach[:, 0].mean()) if all_reached else "not reached",
            fmt(reach[:, 1].mean()) if all_reached else "not reached",
        ])
    header = [axis.name, "seeds", f"eval {short} [95% CI]", "vs reference [95% CI]",
              f"train {short} at 25% / 50% / 100% of samples", "agent-samples / s",
              f"samples to {level:g} train {short}", f"wall s to {level:g}"]
    return md_table(header, rows)
