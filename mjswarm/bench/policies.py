"""What ``mjswarm-bench --policies`` names: scripted references, checkpoints, families of seeds, the baselines.

Each policy of the score table is an *algorithm* with one or more *runs* (marl-eval's ``seed_i``):

- ``random``, ``heuristic``: seeded scripted policies, one run per policy seed 0, 1, 2 (all on the task's same
  evaluation episodes), so their spread over seeds shows as a learned family's does;
- ``planner``, ``zero``: no randomness, one run (marl-eval's block repeats it under ``seed_0 .. seed_{R-1}``,
  R being the most runs of any algorithm of the bench: what playing it R times gives);
- ``PATH`` (a run directory or .pt file): one run, keyed by its ``train.seed``, named after the file;
- ``NAME=PATH,PATH,...``: one algorithm NAME whose runs are those checkpoints (their training seeds);
- ``baselines``: every family of ``results/baselines/manifest.json`` (e.g. ``ippo`` and ``mappo``, 3 seeds each);
- ``benchmarl`` (or ``benchmarl=DIR``): every algorithm ``scripts/benchmarl_compare.py`` trained into
  ``results/benchmarl`` (or DIR), as ``benchmarl-<algorithm>`` with its finished seeds as runs; it plays the tasks
  whose observations are those of the task it trained on.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from mjswarm.policies import SCRIPTED
from mjswarm.typedconfig import ConfigError

SCRIPTED_SEEDS = {"random": (0, 1, 2), "heuristic": (0, 1, 2), "planner": (0,), "zero": (0,)}
"""Policy seeds (runs) of each scripted policy."""

DETERMINISTIC = ("planner", "zero")
"""Scripted policies without randomness: every run of theirs would repeat the first, so one is played, and
marl-eval's block lists it under as many seeds as the bench's other algorithms have (its pipeline wants equal
run counts)."""

DEFAULT_MANIFEST = Path("results") / "baselines" / "manifest.json"
"""Where ``baselines`` is read from (relative to the working directory unless --manifest says otherwise)."""


@dataclass(frozen=True)
class Run:
    """One independent run of an algorithm: a policy seed or a trained checkpoint."""

    key: str
    """marl-eval's run name: ``seed_<seed>``."""
    source: str
    """The scripted policy's name, or the checkpoint's path."""
    seed: int
    """Policy seed (scripted) or training seed (learned)."""
    step_count: int = 0
    """Agent-samples the policy was trained on (marl-eval's ``step_count``; 0 for scripted policies)."""
    sha256: str = ""
    """Checkpoint content hash (a changed file invalidates a finished part); empty for scripted policies."""


@dataclass(frozen=True)
class PolicySpec:
    """An algorithm of the score table and its runs."""

    name: str
    """Its name in the tables and in marl-eval's layout."""
    kind: Literal["scripted", "learned", "benchmarl"]
    """Scripted reference, mjswarm checkpoint(s) or BenchMARL-trained weights."""
    runs: tuple[Run, ...]
    """Its independent runs."""
    trained_on: str = ""
    """benchmarl: the task its runs trained on (their networks are built from its specs)."""

    def identity(self) -> dict[str, Any]:
        """What a finished part must match to be reused."""
        identity = {"name": self.name, "kind": self.kind,
                    "runs": [{"key": r.key, "source": r.source, "seed": r.seed, "sha256": r.sha256} for r in self.runs]}
        if self.trained_on:
            identity["trained_on"] = self.trained_on
        return identity

    def plays(self, task: Any) -> bool:
        """Whether this policy can play ``task``: always, but a BenchMARL one only where every setting's rovers have
        the input size it trained on and its swarm the rover count (its MLPs are built for both)."""
        if self.kind != "benchmarl":
            return True
        from mjswarm.tasks import get_task

        trained = get_task(self.trained_on).env_config()
        return all(env.policy_dim == trained.policy_dim and env.num_agents == trained.num_agents
                   for _, env in task.eval_envs(task.env_config()))

    def load(self, run: Run, env_cfg: Any) -> Any:
        """The policy of ``run`` for environments like ``env_cfg``."""
        from mjswarm.learn.named_policy import load_named_policy

        if self.kind == "scripted":
            return load_named_policy(run.source, env_cfg, run.seed)[0]
        if self.kind == "benchmarl":
            import tempfile

            from mjswarm.benchmarl_policy import load_trained_policy

            algorithm = self.name.removeprefix(BENCHMARL_PREFIX)
            with tempfile.TemporaryDirectory() as folder:  # BenchMARL's experiment folder, never trained in
                return load_trained_policy(self.trained_on, algorithm, Path(run.source), Path(folder))
        return load_named_policy(run.source)[0]


def scripted_spec(name: str) -> PolicySpec:
    """The scripted policy ``name`` with its runs (``SCRIPTED_SEEDS``)."""
    return PolicySpec(name, "scripted", tuple(Run(f"seed_{s}", name, s) for s in SCRIPTED_SEEDS[name]))


def _learned_run(path: str) -> Run:
    from mjswarm.learn.checkpoint import FORMAT, POLICY_FORMAT, load_checkpoint, resolve_checkpoint
    from mjswarm.learn.policy import load_policy

    if not Path(path).exists():
        raise ConfigError(f"policy {path!r}: no such checkpoint or run directory (scripted: {', '.join(SCRIPTED)})")
    file = resolve_checkpoint(path)
    counters = load_checkpoint(file, formats=(FORMAT, POLICY_FORMAT)).get("counters", {})
    seed = load_policy(file).config.train.seed
    digest = hashlib.sha256(file.read_bytes()).hexdigest()
    return Run(f"seed_{seed}", str(path), seed, int(counters.get("samples", 0)), digest)


def _family(name: str, paths: list[str]) -> PolicySpec:
    runs = tuple(_learned_run(p) for p in paths)
    keys = [r.key for r in runs]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"policy {name!r}: its checkpoints repeat a training seed ({', '.join(keys)}); the runs "
                          "of one algorithm are its seeds")
    return PolicySpec(name, "learned", runs)


def _manifest_families(manifest: Path) -> list[PolicySpec]:
    if not manifest.is_file():
        raise ConfigError(f"'baselines' reads {str(manifest)!r}, which does not exist; run from the checkout or "
                          "pass --manifest")
    runs = json.loads(manifest.read_text())["runs"]
    root = manifest.resolve().parents[2]  # results/baselines/manifest.json -> the checkout
    families: dict[str, list[str]] = {}
    for r in runs:
        path = Path(r["checkpoint"])
        for cand in (path, root / path, manifest.parent / "policies" / path.name):
            if cand.exists():
                path = cand
                break
        families.setdefault(r["algo"], []).append(str(path))
    return [_family(algo, paths) for algo, paths in families.items()]


BENCHMARL_PREFIX = "benchmarl-"
DEFAULT_BENCHMARL = Path("results") / "benchmarl"
"""Where ``benchmarl`` is read from: ``scripts/benchmarl_compare.py --out``'s folder (runs/ALGO_sSEED.json)."""


def _benchmarl_families(folder: Path) -> list[PolicySpec]:
    records = sorted((folder / "runs").glob("*_s*.json"))
    if not records:
        raise ConfigError(f"'benchmarl' reads {str(folder / 'runs')!r}, which holds no finished training "
                          "(scripts/benchmarl_compare.py --out writes them)")
    families: dict[tuple[str, str], list[Run]] = {}
    for path in records:
        record = json.loads(path.read_text())
        policy = Path(record["policy"])
        for cand in (policy, folder / "policies" / policy.name):
            if cand.exists():
                policy = cand
                break
        else:
            raise ConfigError(f"{path}: its policy {record['policy']!r} does not exist")
        digest = hashlib.sha256(policy.read_bytes()).hexdigest()
        run = Run(f"seed_{record['seed']}", str(policy), int(record["seed"]), int(record["agent_samples"]), digest)
        families.setdefault((record["algorithm"], record["task"]), []).append(run)
    return [PolicySpec(BENCHMARL_PREFIX + algorithm, "benchmarl", tuple(sorted(runs, key=lambda r: r.seed)), task)
            for (algorithm, task), runs in families.items()]


def parse_policies(items: list[str], manifest: Path = DEFAULT_MANIFEST) -> list[PolicySpec]:
    """The algorithms named by ``--policies`` (see the module docstring), in order; ConfigError for an unknown
    name, a missing checkpoint or a name given twice."""
    specs: list[PolicySpec] = []
    for item in items:
        if item in SCRIPTED_SEEDS:
            specs.append(scripted_spec(item))
        elif item == "baselines":
            specs.extend(_manifest_families(manifest))
        elif item == "benchmarl" or item.startswith("benchmarl="):
            specs.extend(_benchmarl_families(Path(item.partition("=")[2]) if "=" in item else DEFAULT_BENCHMARL))
        elif "=" in item:
            name, paths = item.split("=", 1)
            if not name or not paths:
                raise ConfigError(f"policy {item!r}: expected NAME=PATH[,PATH...]")
            specs.append(_family(name, [p for p in paths.split(",") if p]))
        else:
            path = Path(item)
            name = path.stem if path.suffix == ".pt" else path.name
            specs.append(_family(name, [item]))
    names = [s.name for s in specs]
    bad = [n for n in names if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", n)]
    if bad:
        raise ConfigError(f"policy names {bad}: letters, digits, '_', '.' and '-' only (they name files)")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"policies named twice: {', '.join(dup)} (name a family NAME=PATH,... to tell them apart)")
    return specs
