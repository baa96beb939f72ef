"""The bench loop: evaluate every missing (task, policy) part, then write scores.json and scores.md."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any, TextIO

import mjswarm
from mjswarm.bench.parts import part_path, read_part, run_part, write_json, write_text
from mjswarm.bench.policies import DETERMINISTIC, PolicySpec, scripted_spec
from mjswarm.bench.report import render
from mjswarm.bench.scores import Settings, marl_eval_block, summarise
from mjswarm.tasks import Task


def read_commit(start: Path | None = None) -> str | None:
    """The checkout's commit, read from ``.git`` (HEAD, its ref file or packed-refs; a worktree's ``.git`` file
    too); None outside a checkout."""
    here = (start or Path(mjswarm.__file__)).resolve()
    for folder in (here, *here.parents):
        git = folder / ".git"
        if git.is_file() and git.read_text().startswith("gitdir: "):  # a worktree: its own HEAD, shared refs
            git = (folder / git.read_text()[len("gitdir: "):].strip()).resolve()
        if not git.is_dir():
            continue
        common = (git / (git / "commondir").read_text().strip()).resolve() if (git / "commondir").is_file() else git
        try:
            head = (git / "HEAD").read_text().strip()
            if not head.startswith("ref: "):
                return head
            ref = head[5:]
            if (common / ref).is_file():
                return (common / ref).read_text().strip()
            for line in (common / "packed-refs").read_text().splitlines():
                if line.endswith(" " + ref):
                    return line.split()[0]
        except OSError:
            return None
        return None
    return None


def run_bench(
    tasks: list[Task],
    specs: list[PolicySpec],
    out: Path,
    episodes: int | None = None,
    settings: Settings | None = None,
    command: str = "mjswarm-bench",
    log: TextIO | None = None,
) -> dict[str, Any]:
    """Evaluate what is missing in ``out``, then write ``scores.json`` and ``scores.md``; returns the summary.
    Progress goes to ``log`` (default: stderr)."""
    log = log or sys.stderr
    settings = settings or Settings()
    out.mkdir(parents=True, exist_ok=True)
    parts: dict[tuple[str, str], dict] = {}
    total, i = len(tasks) * len(specs), 0
    for task in tasks:
        n = episodes or task.protocol.episodes
        for spec in specs:
            i += 1
            where = f"[{i}/{total}] {task.name} / {spec.name}"
            if not spec.plays(task):
                print(f"{where}: skipped (the policy does not play this task's observations)", file=log)
                continue
            part = read_part(out, task, spec, n)
            if part is not None:
                print(f"{where}: finished earlier, reused", file=log)
            else:
                print(f"{where}: {len(spec.runs)} run(s) x {n} episodes x {len(task.labels())} setting(s) ...",
                      file=log, flush=True)
                path = part_path(out, task.name, spec.name)
                write_json(path, run_part(task, spec, n, log))
                part = json.loads(path.read_text())  # as a later bench reads it: the same scores fresh or resumed
                print(f"{where}: done in {part['wall_s']:.0f} s", file=log, flush=True)
            parts[(task.name, spec.name)] = part

    references: dict[tuple[str, str], dict] = {}
    for task in tasks:
        n = episodes or task.protocol.episodes
        for ref in dict.fromkeys(("random", task.reference)):
            found = parts.get((task.name, ref)) or read_part(out, task, scripted_spec(ref), n)
            if found is not None:
                references[(task.name, ref)] = found
    names = [s.name for s in specs]
    summary = summarise(tasks, parts, references, names, settings)
    metadata = {
        "command": command,
        "commit": read_commit(),
        "mjswarm_version": mjswarm.__version__,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "statistics": {"reps": settings.reps, "seed": settings.seed, "confidence": settings.confidence,
                       "per_task": "IQM and mean of every episode of every run; bootstrap over runs and episodes "
                                   "(one episode draw shared by the runs, which played the same episodes), "
                                   "percentile intervals",
                       "normalised": "(x - random mean) / (reference mean - random mean), per task and rover count",
                       "aggregate": "IQM and mean over the runs x tasks matrix of normalised run means (rliable), "
                                    "bootstrap stratified by task"},
        "tasks": {t.name: {**t.to_dict(), "protocol": {**t.to_dict()["protocol"],
                                                       "episodes": episodes or t.protocol.episodes}}
                  for t in tasks},
        "policies": {s.name: {"kind": s.kind, "runs": {r.key: {"source": r.source, "seed": r.seed,
                                                              "step_count": r.step_count, "sha256": r.sha256}
                                                      for r in s.runs}} for s in specs},
        "references": {f"{t}/{p}": "this bench" if (t, p) in parts else "an earlier bench into this folder"
                       for (t, p) in references},
        "marl_eval": "marl-eval reads every block but 'summary' and 'metadata' (one environment per scenario): "
                     "data = {k: v for k, v in json.load(f).items() if k not in ('summary', 'metadata')}",
    }
    most = max(len(s.runs) for s in specs)
    repeat = {s.name: most for s in specs if s.kind == "scripted" and s.name in DETERMINISTIC}
    metadata["marl_eval_repeated"] = {name: f"one deterministic run listed as seed_0..seed_{most - 1}"
                                      for name in repeat if most > 1}
    scores = {**marl_eval_block(tasks, parts, repeat), "summary": summary, "metadata": metadata}
    write_json(out / "scores.json", scores)
    write_text(out / "scores.md", render(tasks, summary, metadata, names))
    return summary
