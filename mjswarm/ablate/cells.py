"""A grid expanded into cells: trainings, and evaluations that need a training's checkpoint.

Every cell carries its fully resolved config as plain data (validated here, before any work)
and a digest of everything that decides its result; on resume a finished cell whose digest
still matches is skipped.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from typing import Any, Literal

from mjswarm.ablate.grid import AxisSpec, GridSpec
from mjswarm.config import config_from_dict
from mjswarm.envs.config import EnvConfig
from mjswarm.typedconfig import ConfigError, from_dict, load_yaml, merge, nest, to_dict, validate_tree


@dataclass
class Cell:
    """One job of the grid."""

    id: str
    """Unique, file-name safe: train.<backend>.<axis=value>...s<seed>[.on-<backend>.<axis=value>...]."""
    kind: Literal["train", "eval"]
    """train: learn a policy; eval: run a trained policy deterministically."""
    labels: dict[str, str]
    """Axis name -> value name, plus train_backend, eval_backend (eval only) and seed."""
    config: dict[str, Any]
    """Resolved run config (train) or the evaluation's config (eval), as plain data."""
    depends: str | None = None
    """Id of the training cell whose checkpoint an evaluation runs, or a fine-tuning training starts from."""
    episodes: int = 0
    """Evaluation episodes (eval only)."""
    eval_seed: int = 0
    """Seed of ``mjswarm.learn.evaluate.evaluate`` (eval only)."""
    digest: str = ""
    """Hash of everything that decides this cell's result (a training's digest is part of its evaluations')."""

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Cell:
        return cls(**data)


def _digest(payload: Any) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _non_default(config: dict[str, Any], defaults: dict[str, Any]) -> dict[str, Any]:
    """``config`` without the values that equal the dataclass defaults: digests of it survive adding a config
    field (whose default keeps the old behaviour), while any changed value, or changed default, changes them."""
    out = {}
    for key, value in config.items():
        default = defaults.get(key)
        if isinstance(value, dict) and isinstance(default, dict):
            inner = _non_default(value, default)
            if inner:
                out[key] = inner
        elif key not in defaults or value != default:
            out[key] = value
    return out


_DEFAULTS: dict[str, Any] = {}


def _config_defaults() -> dict[str, Any]:
    if not _DEFAULTS:
        _DEFAULTS.update(to_dict(config_from_dict({})))
    return _DEFAULTS


def _choices(axis: AxisSpec, backend: str) -> list[str]:
    if axis.backends is not None and backend not in axis.backends:
        return [axis.reference]
    return list(axis.values)


def _matches(match: dict[str, str], labels: dict[str, str]) -> bool:
    """Every axis ``match`` names is in ``labels`` with that value."""
    return all(k in labels and labels[k] == v for k, v in match.items())


def _excluded(grid: GridSpec, labels: dict[str, str]) -> bool:
    """True when some ``exclude`` entry matches: every axis it names is in ``labels`` with that value
    (an entry naming an eval axis leaves trainings alone and drops only the matching evaluations)."""
    return any(_matches(match, labels) for match in grid.exclude)


def _label(parts: dict[str, str]) -> str:
    return ".".join(f"{k}={v}" for k, v in parts.items())


def expand(grid: GridSpec) -> list[Cell]:
    """All cells of ``grid``, trainings first; raises ConfigError naming the cell whose config is invalid."""
    base = load_yaml(grid.base_path) if grid.base_path else {}
    base = merge(base, nest(grid.overrides))
    train_axes = [a for a in grid.axes if a.stage == "train"]
    eval_axes = [a for a in grid.axes if a.stage == "eval"]
    cells: list[Cell] = []
    trainings: list[Cell] = []
    for backend in grid.train_backends:
        for values in itertools.product(*(_choices(a, backend) for a in train_axes)):
            picked = {a.name: v for a, v in zip(train_axes, values, strict=True)}
            if _excluded(grid, {"train_backend": backend, **picked}):
                continue
            for seed in grid.seeds:
                # the grid's budget, unless a train-axis value or an amend entry sets train.total_samples
                budget = {"total_samples": grid.budgets.train_samples}
                data = merge(base, {"env": {"backend": backend}, "train": budget})
                for axis in train_axes:
                    data = merge(data, nest(axis.values[picked[axis.name]]))
                for entry in grid.amend:
                    if _matches(entry["match"], {"train_backend": backend, **picked}):
                        data = merge(data, nest(entry["overrides"]))
                data = merge(data, {"train": {"seed": seed}})
                cid = ".".join(p for p in ("train", backend, _label(picked), f"s{seed}") if p)
                try:
                    cfg = config_from_dict(data)
                except ConfigError as exc:
                    raise ConfigError(f"cell {cid}: {exc}") from exc
                config = to_dict(cfg)
                # an axis value may set env.backend itself (the fidelity ladder's rungs): labels say what runs
                actual = cfg.env.backend
                cid = ".".join(p for p in ("train", actual, _label(picked), f"s{seed}") if p)
                labels = {"train_backend": actual, **picked, "seed": str(seed)}
                digest = _digest(["train", _non_default(config, _config_defaults())])
                trainings.append(Cell(cid, "train", labels, config, digest=digest))
    _link_fine_tunings(trainings, train_axes)
    cells.extend(trainings)
    for train in trainings:
        for backend in grid.eval_backends:
            for values in itertools.product(*(_choices(a, backend) for a in eval_axes)):
                picked = {a.name: v for a, v in zip(eval_axes, values, strict=True)}
                if _excluded(grid, {**train.labels, "eval_backend": backend, **picked}):
                    continue
                moved = sum(v != a.reference for a, v in zip(eval_axes, values, strict=True))
                if grid.one_eval_axis_at_a_time and moved > 1:
                    continue
                cells.append(_eval_cell(grid, train, backend, picked, eval_axes))
    _check_one_scenario(cells)
    _check_unique(cells)
    return cells


def _link_fine_tunings(trainings: list[Cell], train_axes: list[AxisSpec]) -> None:
    """Trainings of an axis value with ``init_from`` depend on the training they start from (same seed and other
    labels, whatever backend it runs on); that training's digest joins theirs, so retraining it retrains them."""
    def key(labels: dict[str, str]) -> tuple:
        return tuple(sorted((k, v) for k, v in labels.items() if k != "train_backend"))

    by_labels = {key(t.labels): t for t in trainings}
    done: set[str] = set()

    def link(cell: Cell) -> None:
        if cell.id in done:
            return
        done.add(cell.id)
        for axis in train_axes:
            start = axis.init_from.get(cell.labels[axis.name])
            if start is None:
                continue
            parent = by_labels.get(key({**cell.labels, axis.name: start}))
            if parent is None:
                raise ConfigError(f"axes.{axis.name}.init_from: {cell.id} starts from {axis.name}={start}, "
                                  "which has no training with the same seed and labels (excluded?)")
            link(parent)
            cell.depends = parent.id
            cell.digest = _digest(["train", cell.digest, "init_from", parent.digest])

    for cell in trainings:
        link(cell)


def _check_unique(cells: list[Cell]) -> None:
    seen: set[str] = set()
    for cell in cells:
        if cell.id in seen:
            raise ConfigError(f"axes: two cells are both {cell.id} (an axis value that sets env.backend makes the "
                              "backends list name the same run twice; list one backend there)")
        seen.add(cell.id)


def _check_one_scenario(cells: list[Cell]) -> None:
    """A grid compares policies on one task: its report ranks them by that scenario's primary metric."""
    used = sorted({c.config["env"]["scenario"] for c in cells})
    if len(used) > 1:
        raise ConfigError(f"env.scenario: a grid runs one scenario, its cells use {used}; make a grid per scenario")


def _eval_cell(grid: GridSpec, train: Cell, backend: str, picked: dict[str, str], eval_axes: list[AxisSpec]) -> Cell:
    # the actor sees only LIDAR: evaluations skip the critic's grid
    data = merge(train.config, {"env": {"backend": backend, "occupancy_grid": False, "occupancy": "raster"}})
    data = merge(data, nest(grid.eval_overrides))
    for axis in eval_axes:
        data = merge(data, nest(axis.values[picked[axis.name]]))
    episodes = grid.budgets.eval_episodes
    data = merge(data, {"env": {"num_envs": min(grid.budgets.eval_num_envs, episodes)}})
    cid = ".".join(p for p in (train.id, f"on-{backend}", _label(picked)) if p)
    try:
        env = from_dict(EnvConfig, data["env"], "env")
        validate_tree(env)
    except ConfigError as exc:
        raise ConfigError(f"cell {cid}: {exc}") from exc
    config = {"env": to_dict(env)}
    cid = ".".join(p for p in (train.id, f"on-{env.backend}", _label(picked)) if p)
    labels = {**train.labels, "eval_backend": env.backend, **picked}
    essential = _non_default(config, {"env": _config_defaults()["env"]})
    digest = _digest(["eval", train.digest, essential, episodes, grid.budgets.eval_seed])
    return Cell(cid, "eval", labels, config, train.id, episodes, grid.budgets.eval_seed, digest)
