"""The grid file of ``mjswarm-ablate``: typed, strictly validated, before any work.

    name: fidelity                      # results/<name>/ by default
    base: ../default.yaml               # run config underneath every cell (relative to this file)
    overrides: {env.num_envs: 4}        # dotted overrides for every cell (train and eval)
    train_backends: [kinematic, mujoco]
    eval_backends: [kinematic, mujoco]
    seeds: [0, 1, 2]
    axes:
      - name: reward
        stage: train                    # train: its own training cells; eval: evaluations only
        values: {local: {env.reward_type: local}, global: {env.reward_type: global}}
      - name: fidelity
        stage: eval
        backends: [mujoco]              # varied only where the eval backend is mujoco
        values: {default: {}, latency2: {env.action_latency: 2}}
    amend:                              # overrides for the trainings of some combinations
      - {match: {reward: global}, overrides: {train.total_samples: 96000}}
    eval_overrides: {env.max_steps: 70}  # evaluation environments only
    budgets: {train_samples: 48000, eval_episodes: 10}

Override keys are config paths (``env.*``, ``algo.*``, ``train.*``); an eval-stage axis or
``eval_overrides`` changes only the evaluation env, a train-stage axis training and evaluation.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from mjswarm.typedconfig import ConfigError, from_dict, read_mapping, require

BACKENDS = ("kinematic", "mujoco")
SECTIONS = ("env", "algo", "train")


@dataclass
class AxisSpec:
    """One named axis of the grid: a list of named override sets."""

    name: str
    """Column name in results.csv and the report (letters, digits, '_' and '-')."""
    values: Any
    """Mapping value-name -> override mapping ({dotted.key: value}); the first value is the reference."""
    stage: Literal["train", "eval"] = "eval"
    """train: every value gets its own training cells; eval: values only change the evaluation env."""
    backends: list[Literal["kinematic", "mujoco"]] | None = None
    """Backends where the axis varies (train stage: train backends; eval stage: eval backends).
    Elsewhere only the reference value is used. None: everywhere."""
    init_from: Any = field(default_factory=dict)
    """train stage: mapping value-name -> value-name of this axis: those trainings start from the one of the
    other value with the same seed and other labels (``train.init_from``: fine-tuning, e.g. the kinematic
    policy on each MuJoCo rung), once it has finished. Empty: every training starts fresh."""

    def validate(self) -> None:
        require(_is_name(self.name), f"axes.{self.name}", "name must use letters, digits, '_' or '-'")
        require(self.name not in RESERVED, f"axes.{self.name}", f"name is reserved ({', '.join(RESERVED)})")
        path = f"axes.{self.name}.values"
        require(isinstance(self.values, dict) and len(self.values) >= 1, path, "must be a non-empty mapping")
        for key, sets in self.values.items():
            ok = isinstance(key, str) and _is_name(key)
            require(ok, path, f"value name {key!r} must use letters, digits, '_' or '-'")
            check_overrides(sets, f"{path}.{key}")
            require("train.init_from" not in sets, f"{path}.{key}",
                    "train.init_from is set by the axis's init_from (a value name), not by a path")
            if self.stage == "eval":
                require(not self.init_from, f"axes.{self.name}.init_from", "only a train-stage axis starts "
                        "trainings from others")
                trained = [k for k in sets if k.startswith(("train.", "algo."))]
                require(
                    not trained,
                    f"{path}.{key}",
                    f"{trained} would have no effect on an eval-stage axis (it changes only the evaluation env); "
                    "use stage: train",
                )
        path = f"axes.{self.name}.init_from"
        require(isinstance(self.init_from, dict), path, "must be a mapping value-name -> value-name")
        names = list(self.values)
        for child, parent in self.init_from.items():
            require(child in names and parent in names, path,
                    f"{child!r}: {parent!r} names a value the axis does not have; values: {names}")
            seen = {child}
            while parent in self.init_from:  # a chain of fine-tunings must end at a fresh training
                require(parent not in seen, path, f"{child!r} starts from itself through {sorted(seen)}")
                seen.add(parent)
                parent = self.init_from[parent]
            require(parent not in seen, path, f"{child!r} starts from itself")

    @property
    def reference(self) -> str:
        return next(iter(self.values))


@dataclass
class BudgetSpec:
    """What each cell may spend."""

    train_samples: int = 4800
    """Agent-samples per training cell (train.total_samples); a train-axis value that sets train.total_samples
    gives its cells their own budget."""
    eval_episodes: int = 10
    """Episodes per evaluation cell (deterministic policy)."""
    eval_num_envs: int = 10
    """Environments stepped together in an evaluation (evaluate's ``batch``)."""
    eval_seed: int = 1000
    """Seed of every evaluation (``mjswarm.learn.evaluate.evaluate``): all cells see the same layouts."""
    torch_threads: int | None = None
    """torch threads per cell; None: the machine's cores divided by the workers."""

    def validate(self) -> None:
        require(self.train_samples >= 1, "budgets.train_samples", f"must be >= 1, got {self.train_samples}")
        require(self.eval_episodes >= 1, "budgets.eval_episodes", f"must be >= 1, got {self.eval_episodes}")
        require(self.eval_num_envs >= 1, "budgets.eval_num_envs", f"must be >= 1, got {self.eval_num_envs}")
        require(self.torch_threads is None or self.torch_threads >= 1, "budgets.torch_threads", "must be >= 1")


@dataclass
class ThesisRow:
    """One number of the thesis to print beside ours (the thesis's results table)."""

    match: Any
    """Mapping axis-name -> value-name that selects the cells of this row (train backend: 'train_backend')."""
    label: str
    """Row label in the report."""
    targets: float
    """Targets explored reported by the thesis."""


@dataclass
class ReportSpec:
    """Which analyses the report adds to the per-cell tables."""

    scalability_axis: str | None = None
    """Eval axis whose values are swarm sizes: box plots of the primary metric (targets) and collisions per size
    (Figs. 17-19)."""
    knob_axis: str | None = None
    """Eval axis of fidelity knobs: rank its values by how much they shrink the sim-to-sim gap."""
    effect_axes: list[str] = field(default_factory=list)
    """Eval axes whose values' effect on the primary metric (value minus reference, per backend) gets a table."""
    learner_axis: str | None = None
    """Train axis of learner settings: a table of the primary metric per agent-sample and per wall-second, each value
    against the axis's reference."""
    learner_threshold: float = 80.0
    """learner_axis: the training level of the scenario's primary metric (exploration: targets explored) whose
    samples and wall seconds to reach are reported."""
    thesis: list[ThesisRow] = field(default_factory=list)
    """Thesis numbers to put beside the evaluation results."""
    thesis_eval: Any = None
    """Mapping axis-name -> value-name of the evaluations the thesis table uses (None: reference values)."""
    matrix: Any = None
    """Mapping {rows: TRAIN_AXIS, cols: EVAL_AXIS}: the fidelity ladder (mjswarm/ablate/matrix.py), rungs as the
    eval axis's values in ladder order, a train axis with the same value names; optional ``compare``: pairs of
    train-axis values whose policies get a difference table (e.g. trained on a rung from scratch vs fine-tuned
    there)."""
    notes: str = ""
    """Free text copied into the report (e.g. how the budgets compare with the thesis's)."""


@dataclass
class GridSpec:
    """A whole ablation grid: base config, axes, seeds and budgets."""

    name: str
    """Grid name; the default output directory is results/<name>."""
    description: str = ""
    """One paragraph for the report."""
    base: str | None = None
    """Run config YAML underneath every cell, relative to the grid file (None: the defaults)."""
    overrides: Any = field(default_factory=dict)
    """Dotted overrides applied to every cell."""
    train_backends: list[Literal["kinematic", "mujoco"]] = field(default_factory=lambda: ["kinematic"])
    """Backends policies are trained on."""
    eval_backends: list[Literal["kinematic", "mujoco"]] = field(default_factory=lambda: ["kinematic"])
    """Backends every trained policy is evaluated on."""
    axes: list[AxisSpec] = field(default_factory=list)
    """Named axes of override sets."""
    seeds: list[int] = field(default_factory=lambda: [0])
    """Training seeds (train.seed); every training cell is run once per seed."""
    exclude: list[Any] = field(default_factory=list)
    """Combinations left out: mappings axis-name -> value-name; a cell matching every entry of one is not made."""
    amend: list[Any] = field(default_factory=list)
    """Overrides for some combinations of train-axis values: each ``{match: {AXIS: VALUE, ...}, overrides: {dotted:
    value}}`` applies, after the axes, to the trainings that match every entry of ``match`` (train axes and
    ``train_backend``), e.g. a longer budget for one reward with one layout."""
    eval_overrides: Any = field(default_factory=dict)
    """Dotted overrides applied to evaluation environments only (e.g. env.max_steps, env.layout.num_targets)."""
    one_eval_axis_at_a_time: bool = False
    """Evaluations move at most one eval-stage axis off its reference value (one knob at a time) instead of
    every combination of the eval axes' values."""
    budgets: BudgetSpec = field(default_factory=BudgetSpec)
    """Per-cell budgets."""
    report: ReportSpec = field(default_factory=ReportSpec)
    """Analyses of the report."""
    base_path: str | None = None
    """Resolved path of ``base`` (set by load_grid; not written in the file)."""

    def validate(self) -> None:
        require(_is_name(self.name), "name", f"{self.name!r} must use letters, digits, '_' or '-'")
        require(len(self.train_backends) >= 1, "train_backends", "needs at least one backend")
        require(len(self.eval_backends) >= 1, "eval_backends", "needs at least one backend")
        require(len(self.seeds) >= 1, "seeds", "needs at least one seed")
        require(len(set(self.seeds)) == len(self.seeds), "seeds", f"repeats a seed: {self.seeds}")
        require(all(s >= 0 for s in self.seeds), "seeds", "must be >= 0")
        names = [a.name for a in self.axes]
        require(len(set(names)) == len(names), "axes", f"repeats an axis name: {names}")
        check_overrides(self.overrides, "overrides")
        check_overrides(self.eval_overrides, "eval_overrides")
        eval_axes = [a.name for a in self.axes if a.stage == "eval"]
        for key in ("scalability_axis", "knob_axis"):
            value = getattr(self.report, key)
            if value is not None:
                require(value in eval_axes, f"report.{key}", f"{value!r} is not an eval axis; eval axes: {eval_axes}")
        for value in self.report.effect_axes:
            require(value in eval_axes, "report.effect_axes", f"{value!r} is not an eval axis; eval axes: {eval_axes}")
        train_axes = [a.name for a in self.axes if a.stage == "train"]
        learner = self.report.learner_axis
        if learner is not None:
            require(learner in train_axes, "report.learner_axis",
                    f"{learner!r} is not a train axis; train axes: {train_axes}")
        matrix = self.report.matrix
        if matrix is not None:
            require(isinstance(matrix, dict) and {"rows", "cols"} <= set(matrix) <= {"rows", "cols", "compare"},
                    "report.matrix", f"must be {{rows: TRAIN_AXIS, cols: EVAL_AXIS[, compare: [[ROW, ROW], ...]]}}, "
                    f"got {matrix!r}")
            require(matrix["rows"] in train_axes, "report.matrix.rows",
                    f"{matrix['rows']!r} is not a train axis; train axes: {train_axes}")
            require(matrix["cols"] in eval_axes, "report.matrix.cols",
                    f"{matrix['cols']!r} is not an eval axis; eval axes: {eval_axes}")
            row_values = list(self.axis(matrix["rows"]).values)
            for i, pair in enumerate(matrix.get("compare") or []):
                require(isinstance(pair, list) and len(pair) == 2 and all(v in row_values for v in pair),
                        f"report.matrix.compare[{i}]", f"must be two values of axis {matrix['rows']!r} "
                        f"({row_values}), got {pair!r}")
        selectable = {a.name: list(a.values) for a in self.axes}
        selectable["train_backend"] = list(self.train_backends)
        selectable["eval_backend"] = list(self.eval_backends)
        for i, row in enumerate(self.report.thesis):
            _check_match(row.match, selectable, f"report.thesis[{i}].match")
        for i, match in enumerate(self.exclude):
            _check_match(match, selectable, f"exclude[{i}]")
        trainable = {k: v for k, v in selectable.items() if k == "train_backend" or k in train_axes}
        for i, entry in enumerate(self.amend):
            require(isinstance(entry, dict) and set(entry) == {"match", "overrides"}, f"amend[{i}]",
                    f"must be {{match: {{TRAIN_AXIS: VALUE}}, overrides: {{dotted.key: value}}}}, got {entry!r}")
            _check_match(entry["match"], trainable, f"amend[{i}].match")
            check_overrides(entry["overrides"], f"amend[{i}].overrides")
        if self.report.thesis_eval is not None:
            _check_match(self.report.thesis_eval, selectable, "report.thesis_eval")

    def axis(self, name: str) -> AxisSpec:
        return next(a for a in self.axes if a.name == name)


RESERVED = ("kind", "cell", "status", "seed", "train_backend", "eval_backend", "train_cell", "error")


def _is_name(text: str) -> bool:
    return bool(text) and all(c.isalnum() or c in "_-" for c in text)


def _check_match(match: Any, selectable: dict[str, list[str]], path: str) -> None:
    require(isinstance(match, dict), path, "must be a mapping axis-name -> value-name")
    for axis, value in match.items():
        if axis not in selectable:
            close = difflib.get_close_matches(str(axis), list(selectable), n=1, cutoff=0.5)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise ConfigError(f"{path}: unknown axis '{axis}'{hint} (axes: {', '.join(selectable)})")
        require(value in selectable[axis], f"{path}.{axis}", f"{value!r} is not one of {selectable[axis]}")


def check_overrides(sets: Any, path: str) -> None:
    """An override set is a mapping of dotted keys whose first part is a known section."""
    require(isinstance(sets, dict), path, f"must be a mapping of dotted.key: value, got {sets!r}")
    for key in sets:
        require(isinstance(key, str) and "." in key, path, f"key {key!r} must be dotted, e.g. env.num_agents")
        head = key.split(".", 1)[0]
        if head not in SECTIONS:
            close = difflib.get_close_matches(head, SECTIONS, n=1, cutoff=0.5)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise ConfigError(f"{path}: unknown section '{head}' in '{key}'{hint} (sections: {', '.join(SECTIONS)})")


def load_grid(path: str | Path) -> GridSpec:
    """Read and validate a grid file (the cells' configs are validated by cells.expand)."""
    path = Path(path)
    data = read_mapping(path, "grid file")
    require(bool(data), "grid file", f"{str(path)!r} is empty; a grid needs at least 'name' and 'axes'")
    data.pop("base_path", None)
    grid = from_dict(GridSpec, data)
    for axis in grid.axes:
        axis.validate()
    grid.budgets.validate()
    grid.validate()
    if grid.base is not None:
        base = (path.parent / grid.base).resolve()
        require(base.is_file(), "base", f"{str(base)!r} does not exist")
        grid.base_path = str(base)
    return grid
