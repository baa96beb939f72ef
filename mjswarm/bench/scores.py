"""From finished parts to scores: marl-eval's JSON layout and the aggregate statistics (``mjswarm.stats``).

``scores.json`` holds these blocks:

- ``mjswarm`` (and ``mjswarm_coverage``, one environment per scenario): marl-eval's raw-data layout
  (instadeepai/marl-eval README), one marl-eval task per task (the scalability task one per rover count:
  ``scalability_n03``, ...), one algorithm per policy, one ``seed_i`` per run, each with ``step_0``
  (``step_count``: the agent-samples it was trained on) and ``absolute_metrics``, both listing every metric per
  evaluation episode. marl-eval reads the file once ``summary`` and ``metadata`` are dropped; its pipeline needs
  every algorithm to have as many runs, so the planner's one deterministic run is listed under every seed
  (``bench/policies.py``); a lone checkpoint beside 3-seed families breaks that (pass NAME=CKPT,CKPT,CKPT).
- ``summary``: the statistics below, per task and over tasks (of every scenario together);
- ``metadata``: command, commit, time, protocols, policies and the bootstrap's settings.

Statistics (the standardised MARL evaluation protocol: Gorsane et al. 2022, after Agarwal et al. 2021), of the
task's primary metric:

- per task (and rover count): the IQM of every episode of every run, and the mean, each with a 95% bootstrap
  interval over seeds and episodes (runs resampled, and the task's episodes, one draw shared by all runs since
  they all played the same episodes);
- normalised: ``(x - random) / (reference - random)``, the references being the random policy's and the task's
  reference policy's (the planner's) mean over all their episodes; per task as above (the scalability task
  pools its rover counts, each normalised by its own references);
- over tasks: rliable's aggregate IQM and mean of the runs x tasks matrix of normalised run means, with the
  bootstrap stratified by task (within each task its runs and its episodes resampled).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from mjswarm.stats import Interval, Samples, bootstrap, normalise
from mjswarm.tasks import Task

ENV_NAME = "mjswarm"
"""marl-eval's environment name of the exploration tasks; another scenario's tasks go to ``mjswarm_<scenario>``
(marl-eval wants the same metrics for every task of an environment, and a scenario has metrics of its own)."""


def marl_eval_env(task: Task) -> str:
    """marl-eval's environment name of a task's scenario."""
    return ENV_NAME if task.scenario == "exploration" else f"{ENV_NAME}_{task.scenario}"


@dataclass(frozen=True)
class Settings:
    """How the intervals are computed."""

    reps: int = 2000
    """Bootstrap replications per interval."""
    seed: int = 0
    """Seed of the bootstrap's random draws (the same data give the same intervals)."""
    confidence: float = 0.95
    """Interval coverage."""


def marl_eval_task(task: Task, label: str) -> str:
    """marl-eval's task name of one evaluated setting: the task's, or ``<task>_<label>`` per rover count."""
    return task.name if label == task.name else f"{task.name}_{label}"


def marl_eval_block(tasks: list[Task], parts: dict[tuple[str, str], dict],
                    repeat: dict[str, int] | None = None) -> dict[str, Any]:
    """``{"mjswarm": {task: {algorithm: {"seed_i": {"step_0": {...}, "absolute_metrics": {...}}}}}, ...}``, one
    environment per scenario (``marl_eval_env``).

    ``repeat``: policy -> run count for deterministic policies played once, listed as ``seed_0 .. seed_{R-1}``."""
    repeat = repeat or {}
    envs: dict[str, Any] = {}
    for task in tasks:
        env = envs.setdefault(marl_eval_env(task), {})
        for (task_name, policy), part in parts.items():
            if task_name != task.name:
                continue
            runs = list(part["runs"].items())
            if policy in repeat and len(runs) == 1:
                runs = [(f"seed_{i}", runs[0][1]) for i in range(repeat[policy])]
            for run_key, run in runs:
                for label, records in run["episodes"].items():
                    metrics = {m: [r[m] for r in records] for m in records[0]} if records else {}
                    entry = env.setdefault(marl_eval_task(task, label), {}).setdefault(policy, {})
                    entry[run_key] = {"step_0": {"step_count": run["step_count"], **metrics},
                                      "absolute_metrics": metrics}
    return envs


def samples(part: dict, label: str, metric: str) -> Samples:
    """run key -> per-episode values of ``metric`` at ``label``."""
    return {k: [float(r[metric]) for r in run["episodes"][label]] for k, run in part["runs"].items()}


def _mean_all(s: Samples) -> float:
    values = [x for v in s.values() for x in v]
    return float(np.mean(values)) if values else float("nan")


def _interval(strata: list[Samples], statistic: str, s: Settings, per_run: bool = False) -> dict[str, Any]:
    # every run of a policy plays the task's same episodes: resample them once per replication for all runs
    iv: Interval = bootstrap(strata, statistic, per_run=per_run, reps=s.reps, seed=s.seed, confidence=s.confidence,
                             shared_episodes=True)
    return asdict(iv)


def summarise(tasks: list[Task], parts: dict[tuple[str, str], dict], references: dict[tuple[str, str], dict],
              policies: list[str], settings: Settings) -> dict[str, Any]:
    """Per task, label and policy: IQM, mean and normalised IQM with intervals; per policy, over tasks: the
    aggregate IQM and mean of normalised scores. ``references``: (task, policy) -> part of the random and
    reference policies (from this bench or an earlier one into the same folder)."""
    s = settings
    out: dict[str, Any] = {"tasks": {}, "aggregate": {}}
    # policy -> task -> run -> normalised values of every label; a task leaves it where a label cannot be normalised
    normalised: dict[str, dict[str, Samples]] = {p: {} for p in policies}
    for task in tasks:
        metric = task.protocol.metric
        labels = task.labels()
        low_part, high_part = references.get((task.name, "random")), references.get((task.name, task.reference))
        entry: dict[str, Any] = {"metric": metric, "reference": task.reference, "labels": {}, "normalised": {}}
        spoilt: set[str] = set()
        for label in labels:
            low = _mean_all(samples(low_part, label, metric)) if low_part else float("nan")
            high = _mean_all(samples(high_part, label, metric)) if high_part else float("nan")
            defined = bool(np.isfinite(low) and np.isfinite(high) and high != low)
            rows = {}
            for policy in (p for p in policies if (task.name, p) in parts):
                raw = samples(parts[(task.name, policy)], label, metric)
                rows[policy] = {"iqm": _interval([raw], "iqm", s), "mean": _interval([raw], "mean", s),
                                "normalised_iqm": None}
                if not defined:  # no references in this folder, or planner == random (see stats.normalise)
                    spoilt.add(policy)
                    continue
                norm = {k: list(normalise(v, low, high)) for k, v in raw.items()}
                rows[policy]["normalised_iqm"] = _interval([norm], "iqm", s)
                pooled = normalised[policy].setdefault(task.name, {})
                for k, v in norm.items():
                    pooled.setdefault(k, []).extend(v)
            entry["labels"][label] = {"references": {"random": low, task.reference: high}, "policies": rows}
        for policy in policies:
            if policy in spoilt:
                normalised[policy].pop(task.name, None)
            elif task.name in normalised[policy] and len(labels) > 1:
                entry["normalised"][policy] = _interval([normalised[policy][task.name]], "iqm", s)
        out["tasks"][task.name] = entry
    for policy in policies:
        strata = normalised[policy]
        if strata:
            out["aggregate"][policy] = {"tasks": list(strata),
                                        "iqm": _interval(list(strata.values()), "iqm", s, per_run=True),
                                        "mean": _interval(list(strata.values()), "mean", s, per_run=True)}
    return out
