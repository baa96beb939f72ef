"""One finished (task, policy) pair of a bench: every run's per-episode records, written atomically.

``DIR/parts/<task>/<policy>.json`` holds what the score table needs and the key it was computed under (the
task's settings, the protocol, the policy's runs and checkpoint hashes). A bench that is started again reuses
every part whose key matches and recomputes the others, so a killed bench restarts where it stopped and a
changed protocol (``--episodes``) or checkpoint never mixes with old numbers.
"""

from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from mjswarm.atomic import atomic_write_text, json_safe
from mjswarm.bench.policies import PolicySpec
from mjswarm.tasks import Task, check_policy_fits


def part_key(task: Task, spec: PolicySpec, episodes: int) -> dict[str, Any]:
    """What a finished part must have been computed under to be reused."""
    p = task.to_dict()["protocol"]
    p["episodes"] = episodes
    return {"task": task.name, "scenario": task.scenario, "settings": task.settings(), "protocol": p,
            "policy": spec.identity()}


def part_path(out: Path, task: str, policy: str) -> Path:
    return out / "parts" / task / f"{policy}.json"


def _compact(value: float) -> float | int:
    """A finite float in a part: integral ones as ints, others to 6 decimals (smaller files, exact counts)."""
    return int(value) if value.is_integer() and abs(value) < 2**53 else round(value, 6)


def write_text(path: Path, text: str) -> None:
    """Write ``text`` through a temporary file renamed into place (its folder made first), so ``path`` is never
    half-written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)


def _compact_lists(text: str) -> str:
    """Lists of numbers on one line each: an indented file that a diff can read, without a line per number."""
    return re.sub(r"\[\s*([-0-9.eE,\snul]*?)\s*\]", lambda m: "[" + " ".join(m.group(1).split()) + "]", text)


def write_json(path: Path, data: Any, compact_lists: bool = True) -> None:
    """``data`` as strict JSON (NaN as null), atomically."""
    text = json.dumps(json_safe(data, _compact), indent=1, allow_nan=False) + "\n"
    write_text(path, _compact_lists(text) if compact_lists else text)


def read_part(out: Path, task: Task, spec: PolicySpec, episodes: int) -> dict[str, Any] | None:
    """The finished part of (task, spec) if it was computed under the same key, else None."""
    path = part_path(out, task.name, spec.name)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return data if data.get("key") == json_safe(part_key(task, spec, episodes), _compact) else None


def run_part(task: Task, spec: PolicySpec, episodes: int, log: TextIO | None = None) -> dict[str, Any]:
    """Evaluate every run of ``spec`` on ``task``'s protocol (every rover count for the scalability task).

    Returns ``{"key", "runs": {run key: {"step_count", "episodes": {label: [record, ...]}}}, "wall_s"}``; a
    record is one episode's metrics as ``mjswarm.learn.evaluate.evaluate`` reports them.
    """
    from mjswarm.learn.evaluate import evaluate

    envs = task.eval_envs(task.env_config())
    t0 = time.perf_counter()
    runs: dict[str, Any] = {}
    for run in spec.runs:
        if spec.kind == "learned":
            try:
                task.check_train_seed(run.seed)
            except ValueError as exc:
                print(f"mjswarm-bench: warning: {run.source}: {exc}", file=log or sys.stderr)
        labelled = {}
        for label, env in envs:
            policy = spec.load(run, env)  # a fresh policy per setting: each count scores as if evaluated alone
            check_policy_fits(policy, env)
            result = evaluate(policy, env, episodes, seed=task.protocol.seed, trajectories=False)
            labelled[label] = [{k: v for k, v in r.items() if k != "episode"} for r in result.records]
        runs[run.key] = {"source": run.source, "seed": run.seed, "step_count": run.step_count, "episodes": labelled}
    return {"key": part_key(task, spec, episodes), "runs": runs, "wall_s": time.perf_counter() - t0,
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
