"""Records into rows: results.csv, episodes.csv, and grouped samples for the statistics."""

from __future__ import annotations

import csv
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from mjswarm.ablate.cells import Cell
from mjswarm.ablate.grid import GridSpec
from mjswarm.ablate.stats import Samples
from mjswarm.scenarios import Scenario, scenario_type


def training_wall_s(record: dict[str, Any]) -> float:
    """A finished training cell's own wall seconds, summed over the sessions a resumed one ran in (the cell's
    ``wall_s`` is its last session's)."""
    return float(record["result"].get("train_wall_s", record["wall_s"]))


def scenario_of(cells: Iterable[Cell]) -> type[Scenario]:
    """The scenario the grid's cells run (``expand`` allows one per grid; exploration for no cells)."""
    return scenario_type(next((c.config["env"]["scenario"] for c in cells), "exploration"))


def eval_metrics(scenario: type[Scenario]) -> tuple[str, ...]:
    """Per-episode metrics of an evaluation in results.csv and episodes.csv: the primary metric, the collisions,
    return and length, then the scenario's context (exploration: reachable targets)."""
    return (scenario.primary, "agent_collisions", "obstacle_collisions", "return", "length", *scenario.context_metrics)


def train_metrics(scenario: type[Scenario]) -> tuple[str, ...]:
    """Training metrics averaged over the last tenth of the iterations."""
    return ("return", scenario.primary, "agent_collisions", "obstacle_collisions")


def label_columns(grid: GridSpec) -> list[str]:
    train_axes = [a.name for a in grid.axes if a.stage == "train"]
    eval_axes = [a.name for a in grid.axes if a.stage == "eval"]
    return ["train_backend", *train_axes, "seed", "eval_backend", *eval_axes]


def train_key_names(grid: GridSpec) -> list[str]:
    """Labels that name a trained policy family (all seeds together)."""
    return ["train_backend", *[a.name for a in grid.axes if a.stage == "train"]]


def eval_key_names(grid: GridSpec) -> list[str]:
    return [*train_key_names(grid), "eval_backend", *[a.name for a in grid.axes if a.stage == "eval"]]


def episodes_of(rec: dict[str, Any] | None) -> list[dict[str, float]]:
    if rec is None or rec.get("status") != "ok" or rec["kind"] != "eval":
        return []
    return rec["result"]["episodes"]


def cell_rows(grid: GridSpec, cells: list[Cell], records: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per cell for results.csv (means over the cell's episodes)."""
    scenario = scenario_of(cells)
    rows = []
    for cell in cells:
        rec = records.get(cell.id) or {"status": "missing"}
        row: dict[str, Any] = {"cell": cell.id, "kind": cell.kind, "status": rec["status"]}
        row.update({k: cell.labels.get(k, "") for k in label_columns(grid)})
        row["train_cell"] = cell.depends or ""
        eps = episodes_of(rec)
        row["episodes"] = len(eps)
        for key in eval_metrics(scenario):
            row[key] = sum(e[key] for e in eps) / len(eps) if eps else ""
        result = rec.get("result", {}) if rec["status"] == "ok" else {}
        final = result.get("final", {}) if cell.kind == "train" else {}
        for key in train_metrics(scenario):
            value = final.get(key)
            row[f"train_{key}"] = "" if value is None else value
        row["train_samples"] = result.get("samples", "") if cell.kind == "train" else ""
        row["wall_s"] = rec.get("wall_s", "")
        row["error"] = rec.get("error", "")
        rows.append(row)
    return rows


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    if not rows:
        path.write_text("")
        return
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})


def episode_rows(grid: GridSpec, cells: list[Cell], records: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    metrics = eval_metrics(scenario_of(cells))
    rows = []
    for cell in cells:
        for i, ep in enumerate(episodes_of(records.get(cell.id))):
            row: dict[str, Any] = {"cell": cell.id, **{k: cell.labels.get(k, "") for k in label_columns(grid)}}
            row["episode"] = i
            row.update({k: ep[k] for k in metrics})
            rows.append(row)
    return rows


def select(cells: Iterable[Cell], kind: str, **labels: str) -> list[Cell]:
    return [c for c in cells if c.kind == kind and all(c.labels.get(k) == v for k, v in labels.items())]


def samples(cells: Iterable[Cell], records: dict[str, dict[str, Any]], metric: str) -> Samples:
    """Seed -> per-episode values of ``metric`` over the given evaluation cells."""
    out: Samples = {}
    for cell in cells:
        eps = episodes_of(records.get(cell.id))
        if eps:
            out.setdefault(cell.labels["seed"], []).extend(e[metric] for e in eps)
    return out


def groups(cells: Iterable[Cell], names: list[str]) -> dict[tuple[str, ...], list[Cell]]:
    """Cells grouped by the values of ``names``, in first-seen order."""
    out: dict[tuple[str, ...], list[Cell]] = {}
    for cell in cells:
        out.setdefault(tuple(cell.labels.get(n, "") for n in names), []).append(cell)
    return out
