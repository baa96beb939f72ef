"""The Scenario seam: what a task is, apart from how the rovers move and sense.

``SwarmEnv`` composes a backend (motion and sensing: ``kinematic``, ``mujoco``) with one
scenario, which owns

- its config section: ``Config``, a typed dataclass read from ``env.scenarios.<name>``;
- layouts: ``sample_layout`` / ``adapt_layout`` turn the generator's draw (or a given layout) into the
  episode's; the targets a layout keeps are the markers that the LIDAR's target channel, the critic's
  target layer and the MuJoCo scene show (a scenario without targets keeps none);
- episodes, progress, reward and termination: the hooks below, named after when they run
  (dm_control's ``initialize_episode`` / ``after_step``), each over all E environments at once (VMAS);
- the metrics it reports per episode (``metrics``, ``primary`` ranking policies: best.pt, evaluation
  tables, ablation reports; higher is better);
- the markers it wants in a MuJoCo scene (``scene_markers``: plain data, which the scene builder turns
  into geoms);
- its state, for a bit-identical resume (``state_dict`` / ``load_state_dict``);
- where that state lives: NumPy arrays, or torch tensors on a device (``device``): its hooks are written against
  the array API (``mjswarm.arrays``), so one implementation serves both (``tests/test_array_rules.py`` runs
  every scenario on both).

The common episode metrics (return, length, collisions, physics resets) stay with the env. Scenarios sit
below the envs: they see the env and its config through the protocols ``SwarmView`` and ``EnvSettings``
(what ``mjswarm.envs.core.SwarmEnv`` and ``mjswarm.envs.config.EnvConfig`` provide) and import nothing
of ``mjswarm.envs``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from mjswarm.arrays import on, restored, saved, zeros
from mjswarm.scenarios.sharing import rewards

if TYPE_CHECKING:
    from mjswarm.layout import Layout, LayoutConfig, LayoutGenerator
    from mjswarm.scenarios.registry import ScenarioSections

Metrics = dict[str, np.ndarray]
"""The env's per-episode accumulators, metric name -> [E] float64; a scenario writes its own keys."""


class EnvSettings(Protocol):
    """What a scenario reads of the ``env`` section (``mjswarm.envs.config.EnvConfig``)."""

    scenario: str
    scenarios: ScenarioSections
    """Every scenario's section; a scenario reads its own (``env.scenarios.<name>``)."""
    layout: LayoutConfig
    rover_radius: float
    target_radius: float
    reward_type: str
    collision_weight: float
    mixed_weight: float


class SwarmView(Protocol):
    """What a scenario reads of the batched env it is composed with (``mjswarm.envs.core.SwarmEnv``)."""

    cfg: EnvSettings
    num_envs: int
    num_agents: int
    positions: np.ndarray
    """[E, N, 2] rover centres."""
    obstacles: np.ndarray
    """[E, K, 4] rocks (xmin, ymin, xmax, ymax)."""
    obstacles_valid: np.ndarray
    """[E, K] bool: the slots that hold a rock."""


@dataclass(frozen=True)
class SceneMarkers:
    """Target markers a scenario wants in a MuJoCo scene, as plain data: the scene builder adds one cylinder of
    ``radius`` (and ``env.mujoco.marker_height``) per centre that nothing collides with, named ``target{t}`` in
    this order, on flat ground or standing on the terrain."""

    centres: np.ndarray
    """[T, 2] marker centres, in the layout's target order."""
    radius: float


@dataclass
class StepProgress:
    """What a scenario reports after the rovers moved."""

    found: np.ndarray
    """[E, N] int: units of progress credited to each rover this step (targets, cells); ``info["found"]``."""
    gain: np.ndarray
    """[E, N] each rover's own progress in reward units, before ``env.reward_type`` shares it."""
    collected: np.ndarray | None = None
    """[E, T] bool: targets that disappear this step (the env updates the LIDAR, the grid and the markers)."""


class Scenario:
    """A task over E environments x N rovers; subclasses set the class attributes and override hooks."""

    name: ClassVar[str] = ""
    """Registry name (``env.scenario``) and the name of its section in ``env.scenarios``."""
    Config: ClassVar[type] = object
    """Its typed config dataclass (fields with docstrings and a ``validate``)."""
    metrics: ClassVar[dict[str, str]] = {}
    """Episode metrics it adds to the common ones, name -> label for tables and plots; the primary first."""
    primary: ClassVar[str] = ""
    """The metric that ranks policies (higher is better)."""
    short: ClassVar[str] = ""
    """The primary metric in a word, for table headers and progress bars ("train {short}")."""
    found_label: ClassVar[str] = "found"
    """What ``info["found"]`` counts, as a phrase after a number ("12 targets found")."""
    context_metrics: ClassVar[tuple[str, ...]] = ()
    """Metrics that put the primary in context in per-cell tables (e.g. how many targets were reachable)."""
    state_arrays: ClassVar[tuple[str, ...]] = ("targets", "targets_valid", "targets_alive", "targets_reachable")
    """The array attributes that hold the episode state (what ``state_dict`` saves)."""
    def __init__(self, env_cfg: EnvSettings, num_envs: int, max_targets: int, device: Any = None) -> None:
        self.env_cfg = env_cfg
        self.cfg = getattr(env_cfg.scenarios, self.name)
        self.device = device
        """None: the state is NumPy arrays; else the torch device its tensors live on."""
        e, t = num_envs, max_targets
        self.targets = self._zeros((e, t, 2), np.float64)
        """[E, T, 2] target centres (slots past a layout's targets are invalid)."""
        self.targets_valid = self._zeros((e, t), bool)
        self.targets_alive = self._zeros((e, t), bool)
        """[E, T] targets still there: what the LIDAR's target channel and the markers show."""
        self.targets_reachable = self._zeros((e, t), bool)
        """[E, T] targets some legal rover position can collect."""

    def _zeros(self, shape: tuple[int, ...], dtype: Any) -> Any:
        """A zero array of this scenario's library and device (``arrays.zeros``)."""
        return zeros(shape, dtype, self.device)

    def _here(self, value: np.ndarray) -> Any:
        """A host array as this scenario's (``arrays.on``)."""
        return on(value, self.device)

    # ----------------------------------------------------------------- configuration
    @classmethod
    def check_env(cls, env_cfg: EnvSettings) -> None:
        """Checks of this scenario's section that need the rest of ``env`` (called by EnvConfig.validate)."""

    @classmethod
    def label(cls, metric: str) -> str:
        """Human name of a metric of this scenario (or of a common one)."""
        return cls.metrics.get(metric, metric.replace("_", " "))

    @classmethod
    def headline(cls, record: dict[str, float]) -> str:
        """One episode's result in words (figure titles)."""
        return f"{cls.label(cls.primary)} {record[cls.primary]:.1f}"

    # ----------------------------------------------------------------- when an episode starts
    def sample_layout(self, generator: LayoutGenerator, rng: np.random.Generator) -> Layout:
        """The next episode's layout in one environment, drawn from ``rng``."""
        return self.adapt_layout(generator.sample(rng))

    def adapt_layout(self, layout: Layout) -> Layout:
        """A drawn or given layout as this scenario uses it (e.g. without targets)."""
        return layout

    def load_layout(self, i: int, layout: Layout) -> None:
        """Environment ``i`` starts on ``layout`` (the env checked that it fits the arrays)."""
        n_t = len(layout.targets)
        self.targets[i] = 0.0
        self.targets[i, :n_t] = self._here(np.asarray(layout.targets, dtype=np.float64))
        self.targets_valid[i] = False
        self.targets_valid[i, :n_t] = True
        self.targets_alive[i] = self.targets_valid[i]
        self.targets_reachable[i] = False
        cfg = self.env_cfg
        self.targets_reachable[i, :n_t] = self._here(layout.reachable(cfg.rover_radius, cfg.target_radius))

    def initialize_episodes(self, env: SwarmView, env_ids: np.ndarray, metrics: Metrics) -> None:
        """After the backend placed the rovers of new episodes in ``env_ids``; ``metrics`` are zero there."""

    # ----------------------------------------------------------------- every step
    def after_step(self, env: SwarmView, unstable: np.ndarray, metrics: Metrics) -> StepProgress:
        """After the rovers moved to ``env.positions``: progress, credit and metrics. ``unstable`` [E] marks
        environments whose physics was reset: they make no progress."""
        zero = self._zeros((env.num_envs, env.num_agents), np.int64)
        return StepProgress(found=zero, gain=zero)

    def reward(self, env: SwarmView, progress: StepProgress, collided: np.ndarray) -> np.ndarray:
        """[E, N] float32: the progress shared per ``env.reward_type`` (Eq. 7), minus the collision penalty."""
        cfg = env.cfg
        return rewards(progress.gain, collided, cfg.reward_type, cfg.collision_weight, cfg.mixed_weight)

    def terminated(self, env: SwarmView) -> np.ndarray:
        """[E] bool: the task is done (the env leaves physics resets out)."""
        return self._zeros((env.num_envs,), bool)

    # ----------------------------------------------------------------- MuJoCo
    @classmethod
    def scene_markers(cls, layout: Layout, env_cfg: EnvSettings) -> SceneMarkers | None:
        """The target markers of ``layout``'s MuJoCo scene (None: none)."""
        return None

    # ----------------------------------------------------------------- resume
    def state_dict(self) -> dict[str, Any]:
        """The episode state (``state_arrays``) as tensors, loadable with ``torch.load(..., weights_only=True)``."""
        return {k: saved(getattr(self, k)) for k in self.state_arrays}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore ``state_dict``'s output (ValueError when it does not fit)."""
        for k in self.state_arrays:
            if k not in state:
                raise ValueError(f"saved {self.name} state lacks {k!r}")
            value, mine = state[k], getattr(self, k)
            if tuple(value.shape) != tuple(mine.shape):
                raise ValueError(f"saved {self.name} array {k} {tuple(value.shape)} does not fit {tuple(mine.shape)}")
            setattr(self, k, restored(value, self.device))
