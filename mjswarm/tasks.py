"""Named tasks: a scenario, the environment settings that define it, and how a policy is evaluated on it.

``mjswarm-tasks`` lists them, ``mjswarm-train --task NAME`` trains on one (its settings over the chosen
config), ``mjswarm-eval CKPT --task NAME`` and ``mjswarm-bench`` evaluate by its protocol. Presets
(``configs/``) stay what they are: learners and budgets; a task is what a score means.

A task's environment is the ``feedforward`` preset's (``configs/feedforward.yaml``: the thesis's Table 1, mixed
reward, and the policy features of the default learner before issue #23's recipe) with the task's dotted keys over
it. That preset is frozen, so a task's observation (what TorchRL, BenchMARL, PettingZoo and Gymnasium see) does not
move when the house learner's recipe does (``configs/default.yaml`` adds features of its own; a trained policy reads
its own features anywhere), and ``mjswarm-eval heuristic`` and ``mjswarm-eval heuristic --task thesis_rich`` run
the same world. The keys a task sets are the task: ``mjswarm-train --task`` refuses a ``--set``
that changes one of them (train without ``--task`` for another setting).

Held-out evaluation seeds. Training resets its environments from seed ``train.seed + 1,000,003 k``
(``learn/trainer.py``: k = 0 at the start; k = the iteration where a run restarts without the environments'
state, a MuJoCo resume), and every later episode continues the per-environment random streams spawned from that
root. An evaluation ``evaluate(policy, env, episodes, seed=S)`` resets its batch c of 16 environments from seed
``S + 7919 c`` and plays each environment's first episode (``learn/evaluate.py``). Each root seeds a
``numpy.random.SeedSequence`` whose children draw the layouts, so two streams coincide only when their roots are
equal. ``Task.check_train_seed`` proves that no training root ``T + 1,000,003 k`` (any k) equals one of the
task's evaluation roots for evaluations of up to ``MAX_EVAL_EPISODES`` episodes, and ``mjswarm-train --task``
refuses a train.seed for which it does not hold (seeds 0..999 are safe for every task here). What evaluation
shares with training by design: the fixed map of ``thesis_fixed`` (the thesis evaluates on its training map), and
on rich layouts the few rocks kept near the centre (``env.layout.num_center_obstacles``, drawn from
``env.layout.seed``); targets, the other rocks and the rovers' ring rotation are new in every evaluation episode.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mjswarm.config import Config, config_from_dict
from mjswarm.envs.config import EnvConfig
from mjswarm.resources import resolve_config
from mjswarm.scenarios import SCENARIOS
from mjswarm.typedconfig import ConfigError, load_yaml, merge, nest

TRAIN_RESET_STRIDE = 1_000_003
"""Training resets from ``train.seed + TRAIN_RESET_STRIDE * k`` (``learn/trainer.py``; a test pins it)."""

EVAL_CHUNK_STRIDE = 7919
"""Evaluation batch c resets from ``seed + EVAL_CHUNK_STRIDE * c`` (``learn/evaluate.py``; a test pins it)."""

MAX_EVAL_EPISODES = 10_000
"""The held-out guarantee covers evaluations of up to this many episodes (640 batches of 16)."""

BASE_PRESET = "feedforward"
"""The config every task's environment starts from (its keys override this preset's); frozen."""

EVAL_SEED = 20261215
"""The evaluation seed of every task here: the one ``results/baselines/manifest.json`` was evaluated with, so the
bench reproduces those numbers."""


@dataclass(frozen=True)
class Protocol:
    """How a policy is evaluated on a task: deterministic actions on held-out episodes."""

    seed: int
    """Evaluation seed S: ``evaluate(policy, env, episodes, seed=S)``, batch c of 16 episodes reset from S + 7919 c."""
    episodes: int
    """Episodes per run (per rover count where ``agent_counts`` is set)."""
    max_steps: int
    """Step budget of an episode (``env.max_steps``, in training on the task too)."""
    metric: str = "targets_explored"
    """The primary metric (higher is better): a per-episode key of the evaluation records, a common one
    (``mjswarm.learn.evaluate.METRICS``) or the scenario's."""
    agent_counts: tuple[int, ...] = ()
    """Rover counts a policy is deployed with, each evaluated on the same episodes (the scalability task); empty:
    the task's ``env.num_agents`` only."""


@dataclass(frozen=True)
class Task:
    """A named task: scenario, environment settings and evaluation protocol."""

    name: str
    """Identifier (lower case, digits, underscores), what --task takes."""
    description: str
    """One line for ``mjswarm-tasks``."""
    protocol: Protocol
    """How policies are scored on it."""
    env: dict[str, Any] = field(default_factory=dict)
    """Dotted ``env.*`` keys over the ``feedforward`` preset (``env.max_steps`` comes from the protocol)."""
    scenario: str = "exploration"
    """The scenario (``env.scenario``, ``mjswarm.scenarios``): 'exploration' is the thesis's task."""
    train_config: str = "default"
    """The preset ``mjswarm-train --task`` starts from when --config is not given."""
    reference: str = "planner"
    """The scripted policy whose mean score is 1 in normalised scores (the random policy's is 0)."""
    notes: str = ""
    """What a reader of its scores should know (shown by ``mjswarm-tasks --json`` and the bench report)."""

    # ------------------------------------------------------------------------------------------ availability
    @property
    def unavailable(self) -> str | None:
        """Why the task cannot run in this install (None: it can)."""
        if self.scenario in available_scenarios():
            return None
        return (f"task {self.name!r} needs the {self.scenario!r} scenario (mjswarm.scenarios), which this install "
                f"does not have; available scenarios: {', '.join(sorted(available_scenarios()))}")

    def require_available(self) -> None:
        """ConfigError saying why, where the task cannot run here."""
        if self.unavailable:
            raise ConfigError(self.unavailable)

    # ------------------------------------------------------------------------------------------ settings
    def settings(self) -> dict[str, Any]:
        """Every dotted key the task fixes: its ``env`` keys, the step budget and the scenario."""
        out = dict(self.env)
        out["env.max_steps"] = self.protocol.max_steps
        if "scenario" in {f.name for f in dataclasses.fields(EnvConfig)}:  # an install with the scenario seam
            out["env.scenario"] = self.scenario
        return out

    def check_overrides(self, overrides: list[str] | None) -> None:
        """Refuse ``--set`` items that change a key the task fixes (or a section holding one)."""
        fixed = self.settings()
        for item in overrides or []:
            key = item.split("=", 1)[0].strip()
            for name in fixed:
                if key == name or name.startswith(key + ".") or key.startswith(name + "."):
                    raise ConfigError(
                        f"--set {item!r} changes what task {self.name!r} fixes ({name}={fixed[name]!r}); "
                        f"the task's keys: {', '.join(sorted(fixed))}. Drop --task for another setting"
                    )

    def config(self, base: str | None = None, overrides: list[str] | None = None) -> Config:
        """The run config: ``base`` (a file or preset; default: ``train_config``), the task's keys over it, then
        ``overrides`` (which must leave the task's keys alone). Validated like every config."""
        self.require_available()
        self.check_overrides(overrides)
        data = merge(load_yaml(resolve_config(base or self.train_config)), nest(self.settings()))
        return config_from_dict(data, overrides)

    def env_config(self) -> EnvConfig:
        """The task's environment as evaluation sees it: the ``feedforward`` preset with the task's keys."""
        return self.config(BASE_PRESET).env

    def labels(self) -> list[str]:
        """The evaluated settings: one per rover count (``n03``, ...), else just the task's name."""
        return [f"n{n:02d}" for n in self.protocol.agent_counts] or [self.name]

    def eval_envs(self, env: EnvConfig) -> list[tuple[str, EnvConfig]]:
        """(label, env config) per evaluated setting (``labels``): ``env`` with each rover count, validated."""
        if not self.protocol.agent_counts:
            return [(self.name, env)]
        out = []
        for label, n in zip(self.labels(), self.protocol.agent_counts):
            cfg = dataclasses.replace(env, num_agents=n)
            cfg.validate()
            out.append((label, cfg))
        return out

    # ------------------------------------------------------------------------------------------ held-out seeds
    def eval_roots(self, episodes: int = MAX_EVAL_EPISODES) -> np.ndarray:
        """The seeds evaluation resets from for ``episodes`` episodes (one per batch of ``evaluate``'s size)."""
        return self.protocol.seed + EVAL_CHUNK_STRIDE * np.arange(math.ceil(episodes / _eval_batch()), dtype=np.int64)

    def check_train_seed(self, seed: int) -> None:
        """Raise ConfigError if training with ``train.seed=seed`` could reset from one of the evaluation roots."""
        roots = self.eval_roots()
        hit = np.flatnonzero((roots >= seed) & ((roots - seed) % TRAIN_RESET_STRIDE == 0))
        if hit.size:
            root = int(roots[hit[0]])
            k = (root - seed) // TRAIN_RESET_STRIDE
            when = "its first reset" if k == 0 else f"a restart at iteration {k} (a resume without environment state)"
            raise ConfigError(
                f"train.seed={seed}: {when} would use seed {root}, one of task {self.name!r}'s held-out evaluation "
                f"seeds ({self.protocol.seed} + {EVAL_CHUNK_STRIDE} c); pick another train.seed (0..999 are safe)"
            )

    # ------------------------------------------------------------------------------------------ display
    def line(self) -> str:
        """One line for ``mjswarm-tasks``."""
        p = self.protocol
        counts = f", rovers {p.agent_counts[0]}..{p.agent_counts[-1]}" if p.agent_counts else ""
        status = f"  [unavailable: needs the {self.scenario!r} scenario]" if self.unavailable else ""
        return (f"{self.name:<30} {self.description} ({p.episodes} episodes x {p.max_steps} steps{counts}, "
                f"eval seed {p.seed}, metric {p.metric}){status}")

    def to_dict(self) -> dict[str, Any]:
        """Plain data for ``mjswarm-tasks --json`` and the bench's metadata."""
        p = dataclasses.asdict(self.protocol)
        p["agent_counts"] = list(p["agent_counts"])
        return {"name": self.name, "description": self.description, "scenario": self.scenario,
                "available": self.unavailable is None, "unavailable": self.unavailable, "env": dict(self.env),
                "settings": self.settings(),
                "protocol": p, "train_config": self.train_config, "reference": self.reference, "notes": self.notes}

    def validate(self) -> None:
        """Checks of the definition itself (the config it builds is checked by ``config``)."""
        p = self.protocol
        if not re.fullmatch(r"[a-z][a-z0-9_]*", self.name):
            raise ConfigError(f"task name {self.name!r}: lower-case letters, digits and underscores only")
        if "\n" in self.description or not self.description:
            raise ConfigError(f"task {self.name!r}: the description must be one non-empty line")
        if p.seed < 0 or p.episodes < 1 or p.max_steps < 1:
            raise ConfigError(f"task {self.name!r}: needs seed >= 0, episodes >= 1 and max_steps >= 1, got {p}")
        if list(p.agent_counts) != sorted(set(p.agent_counts)) or any(n < 1 for n in p.agent_counts):
            raise ConfigError(f"task {self.name!r}: agent_counts must be increasing and >= 1, got {p.agent_counts}")
        bad = [k for k in self.env if not k.startswith("env.") or k == "env.max_steps"]
        if bad:
            raise ConfigError(f"task {self.name!r}: env keys must be env.* (env.max_steps is the protocol's): {bad}")
        if self.unavailable is None and p.metric not in scenario_metrics(self.scenario):
            allowed = sorted(scenario_metrics(self.scenario))
            raise ConfigError(f"task {self.name!r}: metric {p.metric!r} is not one of {allowed}")


def _eval_batch() -> int:
    """``evaluate``'s batch size: the number of episodes reset from one root."""
    from mjswarm.learn.evaluate import evaluate

    return int(inspect.signature(evaluate).parameters["batch"].default)


def available_scenarios() -> set[str]:
    """Scenarios this install can run: those ``mjswarm.scenarios`` registers ('exploration', the thesis's task,
    among them)."""
    return set(SCENARIOS)


def scenario_metrics(scenario: str) -> set[str]:
    """Per-episode metrics an evaluation on ``scenario`` records: the common ones and the scenario's own."""
    from mjswarm.learn.evaluate import METRICS

    return {*METRICS, *getattr(SCENARIOS.get(scenario), "metrics", {})}


# ---------------------------------------------------------------------------------------------- the tasks
_THESIS = {"env.num_agents": 7, "env.layout.num_targets": 140, "env.backend": "kinematic"}
_RICH = {**_THESIS, "env.layout.mode": "rich"}
_MUJOCO = {**_RICH, "env.backend": "mujoco"}
_THESIS_PROTOCOL = Protocol(seed=EVAL_SEED, episodes=100, max_steps=100)

TASKS: dict[str, Task] = {
    t.name: t
    for t in (
        Task(
            "thesis_fixed", "the thesis task on its single fixed map: 7 rovers, 140 targets (kinematic)",
            _THESIS_PROTOCOL, {**_THESIS, "env.layout.mode": "fixed"},
            notes="Every episode starts on the same map (the thesis evaluates on its training map), so a deterministic "
                  "policy repeats one episode: only stochastic policies spread.",
        ),
        Task(
            "thesis_rich", "the thesis task on rich layouts, new in every episode: 7 rovers, 140 targets (kinematic)",
            _THESIS_PROTOCOL, _RICH,
        ),
        Task(
            "thesis_rich_mujoco_slide", "thesis_rich in MuJoCo with the slide rover (x/y servos, 0.5 s guidance)",
            _THESIS_PROTOCOL, {**_MUJOCO, "env.mujoco.rover": "slide", "env.mujoco.guidance_period": 0.5},
            train_config="mujoco/slide",
            notes="100 episodes as on the kinematic backend: 16 episodes of the slide rover took ~2.5 s.",
        ),
        Task(
            "thesis_rich_mujoco_diffdrive",
            "thesis_rich in MuJoCo with the diffdrive rover (two driven wheels, go-to-goal control, 1.5 s guidance)",
            dataclasses.replace(_THESIS_PROTOCOL, episodes=20),
            {**_MUJOCO, "env.mujoco.rover": "diffdrive", "env.mujoco.guidance_period": 1.5},
            train_config="mujoco/diffdrive",
            notes="20 episodes, not 100: a 1.5 s guidance step is 150 physics steps of 0.01 s and 15 controller "
                  "updates, ~3x the slide rover's cost per step.",
        ),
        Task(
            "thesis_rich_mujoco_terrain",
            "thesis_rich_mujoco_diffdrive on rough terrain: hills, craters and roughness under the rovers and rocks",
            dataclasses.replace(_THESIS_PROTOCOL, episodes=20),
            {**_MUJOCO, "env.mujoco.rover": "diffdrive", "env.mujoco.guidance_period": 1.5,
             "env.mujoco.world": "terrain"},
            train_config="mujoco/diffdrive_terrain",
            notes="The terrain of each layout is seeded by the layout; the LIDAR follows the ground (its default "
                  "rule), so a policy sees the flat map's readings and only the physics differs. 20 episodes: "
                  "the wheel-heightfield contacts cost ~1.5x flat ground.",
        ),
        Task(
            "scalability", "7-rover training on rich layouts, 100 targets, 70 steps; deployed with 3 to 20 rovers",
            Protocol(seed=EVAL_SEED, episodes=100, max_steps=70, agent_counts=(3, 5, 7, 9, 11, 13, 15, 17, 20)),
            {"env.num_agents": 7, "env.layout.num_targets": 100, "env.backend": "kinematic", "env.layout.mode": "rich"},
            notes="The thesis's Figs. 17-19 (configs/ablations/baselines.yaml, axis rovers): each rover count is "
                  "scored against its own random and planner references; the task's normalised score pools the counts.",
        ),
        Task(
            "coverage", "cover the map: 7 rovers sweep rich layouts, scored by the area they pass (coverage scenario)",
            Protocol(seed=EVAL_SEED, episodes=100, max_steps=100, metric="coverage"),
            {"env.num_agents": 7, "env.backend": "kinematic", "env.layout.mode": "rich"},
            scenario="coverage", reference="heuristic",
            notes="Normalised against the LIDAR heuristic, not the planner: the planner plans tours of targets and a "
                  "coverage layout has none (it covers ~5% of the free area, random actions ~17%, the heuristic ~70%).",
        ),
    )
}
"""Every task, by name."""


def task_names(available_only: bool = False) -> list[str]:
    """Every task's name, in registry order (``available_only``: those this install can run)."""
    return [n for n, t in TASKS.items() if not available_only or t.unavailable is None]


def get_task(name: str, allow_unavailable: bool = False) -> Task:
    """The task ``name``; ConfigError naming the known tasks (and the nearest) otherwise, or saying why it cannot
    run here."""
    task = TASKS.get(name)
    if task is None:
        close = difflib.get_close_matches(name, list(TASKS), n=1, cutoff=0.5)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ConfigError(f"unknown task {name!r}{hint} (tasks: {', '.join(TASKS)})")
    if not allow_unavailable:
        task.require_available()
    return task


def check_policy_fits(policy: Any, env: EnvConfig) -> None:
    """A trained policy reads its own ``env.features`` anywhere (``as_seen_by``), but its LIDAR must have as many
    beams as the task's: ConfigError otherwise, before any episode runs."""
    trained = getattr(getattr(policy, "config", None), "env", None)
    if trained is not None and trained.lidar_beams != env.lidar_beams:
        raise ConfigError(f"the policy was trained with env.lidar_beams={trained.lidar_beams}; this task's LIDAR has "
                          f"{env.lidar_beams} beams")
