"""``scores.md``: the aggregate table over tasks first, then one table per task, from ``scores.json``'s blocks."""

from __future__ import annotations

import math
from typing import Any

from mjswarm.tasks import Task

STATISTICS = (
    "Statistics (`mjswarm/stats.py`): per task, the interquartile mean (IQM: the mean of the middle 50%) of the "
    "primary metric over every episode of every run, and the mean, each with a 95% bootstrap interval over seeds "
    "and episodes (runs resampled with replacement, and the episodes with them: every run of a task plays the same "
    "episodes, so one draw of episodes serves all its runs; percentile intervals). Normalised: 0 = the random "
    "policy's mean on the task, 1 = the reference policy's (the privileged planner unless the task says "
    "otherwise). Over tasks: rliable's aggregate IQM and mean of the runs x tasks matrix of each run's mean "
    "normalised score, the bootstrap stratified by task. Runs: a learned family's training seeds; random and "
    "heuristic: policy seeds 0, 1, 2; the planner has no randomness: one run. Every run of every policy plays "
    "the same evaluation episodes of a task."
)


def _fmt(entry: dict[str, Any] | None, digits: int) -> str:
    if entry is None:
        return "n/a"
    value, lo, hi = entry["value"], entry["lo"], entry["hi"]
    if value is None or not math.isfinite(value):
        return "n/a"
    if lo is None or not math.isfinite(lo):
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|",
            *("| " + " | ".join(r) + " |" for r in rows)]


def aggregate_table(summary: dict[str, Any], policies: list[str]) -> list[str]:
    """The table over tasks of normalised scores (the README's score table shows it)."""
    rows = []
    for policy in policies:
        agg = summary["aggregate"].get(policy)
        if agg is None:
            rows.append([policy, "-", "n/a", "n/a"])
            continue
        rows.append([policy, str(len(agg["tasks"])), _fmt(agg["iqm"], 2), _fmt(agg["mean"], 2)])
    return _table(["policy", "tasks", "normalised IQM [95% CI]", "normalised mean [95% CI]"], rows)


def render(tasks: list[Task], summary: dict[str, Any], metadata: dict[str, Any], policies: list[str]) -> str:
    out = ["# mjswarm benchmark scores", "",
           f"`{metadata['command']}` at commit `{metadata['commit'] or 'unknown'}` ({metadata['created']}); "
           f"{metadata['statistics']['reps']} bootstrap replications, seed {metadata['statistics']['seed']}.", "",
           STATISTICS, "", "## Over tasks (normalised: 0 = random, 1 = reference)", ""]
    out += aggregate_table(summary, policies)
    spans = {p: a["tasks"] for p, a in summary["aggregate"].items()}
    if len({tuple(v) for v in spans.values()}) > 1:
        out += ["", "Policies cover different tasks here (those with both references): " +
                "; ".join(f"{p}: {', '.join(v)}" for p, v in spans.items()) + "."]
    for task in tasks:
        entry = summary["tasks"][task.name]
        p = task.protocol
        episodes = metadata["tasks"][task.name]["protocol"]["episodes"]  # the protocol's, or --episodes
        out += ["", f"## {task.name}", "", f"{task.description}. Protocol: {episodes} episodes per run x {p.max_steps} "
                f"steps from evaluation seed {p.seed}, metric `{p.metric}`, reference `{task.reference}`."
                + (f" {task.notes}" if task.notes else ""), ""]
        multi = len(entry["labels"]) > 1
        rows = []
        for label, block in entry["labels"].items():
            for policy, row in block["policies"].items():
                runs = metadata["policies"][policy]["runs"]
                rows.append([policy, *([label] if multi else []), f"{len(runs)} x {row['iqm']['n'] // len(runs)}",
                             _fmt(row["iqm"], 1), _fmt(row["mean"], 1), _fmt(row["normalised_iqm"], 2)])
        header = ["policy", *(["rovers"] if multi else []), "runs x episodes", f"IQM {p.metric} [95% CI]",
                  "mean [95% CI]", "normalised IQM [95% CI]"]
        out += _table(header, rows)
        if multi and entry["normalised"]:
            out += ["", "All rover counts, normalised (each count by its own references):", ""]
            out += _table(["policy", "normalised IQM [95% CI]"],
                          [[policy, _fmt(iv, 2)] for policy, iv in entry["normalised"].items()])
    return "\n".join(out) + "\n"
