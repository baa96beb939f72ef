"""The batched swarm environment: state, sensing, collisions and episode bookkeeping.

``SwarmEnv`` composes a backend with a scenario (``mjswarm/scenarios``). It holds what every
task shares - layouts, collisions, the common metrics, auto-reset, observations - and asks the
scenario for layouts, progress, rewards, termination and its metrics (``self.scenario``). A
backend subclass provides the hooks named after when they run: ``_initialize_episodes`` (after
new layouts are loaded), ``_apply_guidance`` (move the rovers for one guidance step),
``_on_targets_collected`` (targets disappeared) and ``_scan_lidar`` / ``_observe_grid`` (sense).

The state lives where ``env.device`` says: NumPy arrays on the host, or torch tensors on a device beside a
batched physics backend (``warp``), where the same code runs through ``mjswarm.arrays`` and a step's only
host contacts are one check of the actions and, when an episode ends, which environments restart (their new
layouts are drawn on the host).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mjswarm.arrays import copy, namespace, on, restored, saved, to_host, zeros
from mjswarm.envs import rules
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.faults import FaultState
from mjswarm.envs.features import FeatureState
from mjswarm.layout import Layout, LayoutGenerator
from mjswarm.scenarios import Scenario, make_scenario
from mjswarm.sensing.lidar import encode_lidar, lidar_scan
from mjswarm.sensing.occupancy import OccupancyRaster

COMMON_KEYS = ("agent_collisions", "obstacle_collisions", "physics_resets")
"""Episode metrics of every scenario (after return, length and the scenario's own)."""


def episode_keys(scenario: type[Scenario] | Scenario) -> tuple[str, ...]:
    """The per-episode statistics a scenario's episodes report (``info["episode"]``), in order."""
    return ("return", "length", *scenario.metrics, *COMMON_KEYS)


_STATE_ARRAYS = ("positions", "obstacles", "obstacles_valid", "step_count")
"""The per-environment arrays of ``SwarmEnv`` that ``state_dict`` saves (the scenario saves its own)."""


@dataclass
class Observation:
    """What the learner sees: per-rover LIDAR, positions and the shared occupancy grid."""

    lidar: np.ndarray
    """[E, N, 3 * B] float32 in [0, 1]: agents | targets | obstacles, 1.0 = nothing in range."""
    positions: np.ndarray
    """[E, N, 2] float32 rover centres in metres."""
    grid: np.ndarray | None
    """[E, 3, H, W] uint8 occupancy (agents, targets, rocks), or None when not computed."""
    features: np.ndarray | None = None
    """[E, N, F] float32 policy inputs beyond the LIDAR (``env.features``), or None when all are off."""
    elapsed: np.ndarray | None = None
    """[E] int64 guidance steps elapsed in each environment's episode: 0 at its first observation, where a
    policy with memory starts afresh (None: not known, e.g. an observation saved before the field existed)."""

    def copy(self) -> Observation:
        return Observation(*(None if v is None else copy(v) for v in vars(self).values()))

    def policy_input(self) -> np.ndarray:
        """[E, N, 3 * B + F] what the shared actor sees: the LIDAR, then the features."""
        if self.features is None:
            return self.lidar
        return namespace(self.lidar).concat([self.lidar, self.features], axis=-1)

    def state_dict(self) -> dict:
        """The arrays as tensors (for checkpoints loaded with weights_only=True)."""
        return {k: None if v is None else saved(v) for k, v in vars(self).items()}

    @classmethod
    def from_state_dict(cls, state: dict) -> Observation:
        return cls(**{k: None if v is None else v.numpy().copy() for k, v in state.items()})

    def take(self, mask: np.ndarray, source: Observation) -> None:
        """Overwrite the environments selected by ``mask`` with those of ``source``."""
        self.lidar[mask] = source.lidar[mask]
        self.positions[mask] = source.positions[mask]
        if self.grid is not None and source.grid is not None:
            self.grid[mask] = source.grid[mask]
        if self.features is not None and source.features is not None:
            self.features[mask] = source.features[mask]
        if self.elapsed is not None and source.elapsed is not None:
            self.elapsed[mask] = source.elapsed[mask]


@dataclass
class GuidanceOutcome:
    """What a backend reports after moving the rovers for one guidance step."""

    positions: np.ndarray
    """[E, N, 2] rover centres at the end of the step."""
    obstacle_contact: np.ndarray
    """[E, N] bool: the rover hit a rock or a wall (its move was cancelled, or a contact occurred)."""
    agent_contact: np.ndarray | None = None
    """[E, N] bool rover-rover contact, or None to use the centre-distance rule."""
    agent_pairs: np.ndarray | None = None
    """[E] touching pairs this step, or None to use the centre-distance rule."""
    unstable: np.ndarray | None = None
    """[E] bool: the physics of this environment diverged; it is reset and flagged."""


@dataclass
class StepResult:
    """One batched step. ``obs`` already belongs to the next episode where ``done``."""

    obs: Observation
    rewards: np.ndarray
    """[E, N] float32."""
    terminated: np.ndarray
    """[E] bool: every reachable target was collected."""
    truncated: np.ndarray
    """[E] bool: the step limit was reached (or the physics was reset)."""
    info: dict = field(default_factory=dict)
    """found [E, N], collided [E, N], agent_collisions [E], obstacle_collisions [E],
    physics_reset [E], final_obs (Observation, valid where done) and episode (stats, valid where done)."""

    @property
    def done(self) -> np.ndarray:
        return self.terminated | self.truncated


class SwarmEnv:
    """E environments x N rovers in arrays running ``cfg.scenario``; subclasses provide the motion and may
    replace sensing."""

    backend = "base"

    def __init__(self, cfg: EnvConfig, autoreset: bool = True) -> None:
        cfg.validate()
        self.cfg = cfg
        self.autoreset = autoreset
        self.num_envs = cfg.num_envs
        self.num_agents = cfg.num_agents
        self.obs_dim = cfg.obs_dim
        self.map_size = tuple(float(v) for v in cfg.layout.map_size)
        self.generators = [LayoutGenerator(cfg.layout, cfg.num_agents, cfg.rover_radius) for _ in range(self.num_envs)]
        num_targets, num_obstacles = self.generators[0].capacity()
        e, n = self.num_envs, self.num_agents
        self.device = None if cfg.device == "host" else cfg.device
        """None: the state is NumPy arrays; else the torch device its tensors live on (``env.device``)."""
        self.xp = np if self.device is None else namespace(zeros((0,), bool, self.device))
        """The array library of the state (``mjswarm.arrays``)."""
        dev = self.device
        self.scenario = make_scenario(cfg, e, num_targets, dev)
        self.positions = zeros((e, n, 2), np.float64, dev)
        self.obstacles = zeros((e, num_obstacles, 4), np.float64, dev)
        self.obstacles_valid = zeros((e, num_obstacles), bool, dev)
        self.step_count = zeros((e,), np.int64, dev)
        self.layouts: list[Layout | None] = [None] * e
        self.raster = OccupancyRaster(self.map_size, cfg.grid_cells) if cfg.occupancy_grid else None
        self._rock_grid = None if self.raster is None else zeros((e, *self.raster.shape), np.uint8, dev)
        self._target_count = None if self.raster is None else zeros((e, *self.raster.shape), np.uint8, dev)
        self._stats = {k: zeros((e,), np.float64, dev) for k in episode_keys(self.scenario)}
        self.memory = FeatureState(cfg.features, e, n, self.map_size, cfg.max_action, cfg.max_steps,
                                   self.scenario.targets.shape[1], device=dev)
        self.faults = FaultState(cfg.faults, e, n, cfg.lidar_beams)
        self.seed_slots = (0, e)
        """(first slot, slots): where these environments sit in the seed tree of ``reset`` - a worker of a
        pool holding environments [a, a + E) of T gets (a, T), so it draws exactly what they draw serially."""
        self._rngs = [np.random.default_rng(s) for s in np.random.SeedSequence().spawn(e)]
        self._noise_rngs = [np.random.default_rng(s) for s in np.random.SeedSequence().spawn(e)]
        self._started = False

    # ----------------------------------------------------------------- public API
    @property
    def targets(self) -> np.ndarray:
        """[E, T, 2] the scenario's target centres (what the LIDAR's target channel senses)."""
        return self.scenario.targets

    @property
    def targets_valid(self) -> np.ndarray:
        """[E, T] bool: slots holding a target of the layout."""
        return self.scenario.targets_valid

    @property
    def targets_alive(self) -> np.ndarray:
        """[E, T] bool: targets not collected yet."""
        return self.scenario.targets_alive

    @property
    def targets_reachable(self) -> np.ndarray:
        """[E, T] bool: targets some legal rover position can collect."""
        return self.scenario.targets_reachable

    @property
    def grid_shape(self) -> tuple[int, int, int] | None:
        return None if self.raster is None else (3, *self.raster.shape)

    def reset(self, seed: int | None = None) -> Observation:
        """Start a new episode in every environment; the same seed gives the same rollouts."""
        first, slots = self.seed_slots
        mine = slice(first, first + self.num_envs)
        # one stream per environment, then LIDAR noise and faults (children are the same whatever their count)
        children = np.random.SeedSequence(seed).spawn(slots + 2)
        self._rngs = [np.random.default_rng(s) for s in children[mine]]
        self._noise_rngs = [np.random.default_rng(s) for s in children[slots].spawn(slots)[mine]]
        self.faults.seed(children[slots + 1].spawn(slots)[mine])
        self._start_episodes(np.arange(self.num_envs))
        self._started = True
        return self.observe()

    def reset_envs(self, env_ids: np.ndarray) -> Observation:
        """Start new episodes in the environments ``env_ids`` only (each from its own layout stream, as an
        auto-reset would), the others untouched; the observation of every environment. For wrappers that reset
        finished environments themselves (TorchRL's ``_reset`` mask); needs a ``reset`` first."""
        if not self._started:
            raise RuntimeError("call reset() before reset_envs()")
        ids = np.asarray(env_ids, dtype=np.int64).reshape(-1)
        if ids.size and (ids.min() < 0 or ids.max() >= self.num_envs):
            raise ValueError(f"env_ids must lie in [0, {self.num_envs}), got {ids.tolist()}")
        if ids.size:
            self._start_episodes(ids)
        return self.observe()

    def step(self, actions: np.ndarray) -> StepResult:
        """Apply guidance actions [E, N, 2] (clipped to +-max_action) and advance one step."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        actions = self._check_actions(actions)
        xp = self.xp
        clipped = self.faults.actions(xp.clip(actions, -self.cfg.max_action, self.cfg.max_action))
        previous = copy(self.positions)
        outcome = self._apply_guidance(clipped)
        e = self.num_envs
        unstable = (zeros((e,), bool, self.device) if outcome.unstable is None
                    else xp.astype(outcome.unstable, xp.bool))
        positions = xp.where(unstable[:, None, None], previous, outcome.positions)
        self.positions = positions
        self.memory.record_step(positions, xp.where(unstable[:, None, None], 0.0, clipped), self.targets,
                                self.targets_valid)
        obstacle_flag = xp.astype(outcome.obstacle_contact, xp.bool) & ~unstable[:, None]

        if outcome.agent_contact is None or outcome.agent_pairs is None:
            agent_flag, pairs = rules.agent_contacts(positions, self.cfg.collision_radius)
        else:
            agent_flag, pairs = xp.astype(outcome.agent_contact, xp.bool), outcome.agent_pairs
        agent_flag = agent_flag & ~unstable[:, None]
        pairs = xp.where(unstable, 0, pairs)

        s = self._stats
        progress = self.scenario.after_step(self, unstable, s)
        collected = progress.collected
        if collected is not None and (self.device is not None or collected.any()):  # no wait on a device
            if self._target_count is not None:
                self.raster.add_discs(self._target_count, self.targets, collected, self.cfg.target_radius, -1)
            self._on_targets_collected(collected)
        collided = obstacle_flag | agent_flag
        reward = self.scenario.reward(self, progress, collided)
        reward[unstable] = 0.0

        self.step_count += 1
        obstacle_count = xp.sum(obstacle_flag, axis=1, dtype=xp.int64)
        s["return"] += xp.sum(reward, axis=1)
        s["length"] += 1
        s["agent_collisions"] += pairs
        s["obstacle_collisions"] += obstacle_count
        s["physics_resets"] += xp.astype(unstable, xp.float64)
        terminated = self.scenario.terminated(self) & ~unstable
        truncated = ((self.step_count >= self.cfg.max_steps) & ~terminated) | unstable
        self.faults.after_step()

        obs = self.observe()
        done = terminated | truncated
        info = {
            "found": progress.found,
            "collided": collided,
            "agent_collisions": pairs,
            "obstacle_collisions": obstacle_count,
            "physics_reset": unstable,
            "final_obs": None,
            "episode": None,
        }
        ended = np.flatnonzero(to_host(done))  # the one wait on a device: new layouts are drawn on the host
        if ended.size:
            info["episode"] = {k: copy(v) for k, v in s.items()}
            info["episode"]["done"] = copy(done)
            if self.autoreset:
                info["final_obs"] = obs.copy()
                self._start_episodes(ended)
                obs.take(done, self.observe())
        return StepResult(obs, reward, terminated, truncated, info)

    def observe(self) -> Observation:
        """Sense the current state of every environment."""
        scan = self._scan_lidar()
        lidar = encode_lidar(scan, self.cfg.lidar_range, self.cfg.lidar_occlusion)
        if self.cfg.lidar_noise > 0:  # host state only (EnvConfig.validate)
            for i, rng in enumerate(self._noise_rngs):  # per environment, so shards draw what serial draws
                lidar[i] += rng.normal(0.0, self.cfg.lidar_noise, lidar.shape[1:]).astype(np.float32)
            np.clip(lidar, 0.0, 1.0, out=lidar)
        if self.device is None:  # faults: host state only; with none, degrading changes nothing
            self.faults.degrade_lidar(lidar)
        grid = self._observe_grid() if self.raster is not None else None
        features = self.memory.observe(self.faults.believed_positions(self.positions), self.step_count,
                                       self.targets, self.targets_alive)
        xp = self.xp
        return Observation(lidar, xp.astype(self.positions, xp.float32), grid, features, copy(self.step_count))

    def close(self) -> None:
        """Release backend resources (nothing for the kinematic backend)."""

    # ----------------------------------------------------------------- resume
    resumable = True
    """Whether ``state_dict`` captures everything (a backend with physics state of its own sets False)."""

    def state_dict(self) -> dict:
        """The full episode state (arrays as tensors, RNG states as plain data): what a bit-identical resume
        needs, loadable with ``torch.load(..., weights_only=True)``."""
        arrays = {name: saved(getattr(self, name)) for name in _STATE_ARRAYS}
        if self.raster is not None:
            arrays["rock_grid"], arrays["target_count"] = saved(self._rock_grid), saved(self._target_count)
        return {
            "backend": self.backend,
            "shape": [self.num_envs, self.num_agents, *self.targets.shape[1:2], *self.obstacles.shape[1:2]],
            "arrays": arrays,
            "stats": {k: saved(v) for k, v in self._stats.items()},
            "layouts": [None if lay is None else {k: saved(getattr(lay, k)) for k in ("agents", "targets", "obstacles")}
                        | {"map_size": list(lay.map_size)} for lay in self.layouts],
            "scenario_name": self.scenario.name,
            "scenario": self.scenario.state_dict(),
            "rngs": [r.bit_generator.state for r in self._rngs],
            "noise_rngs": [r.bit_generator.state for r in self._noise_rngs],
            "memory": self.memory.state_dict(),
            "faults": self.faults.state_dict(),
            "started": self._started,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore what ``state_dict`` saved; raises ValueError when it belongs to another environment."""
        if "shards" in state:
            raise ValueError(f"saved environment state is that of env.workers={len(state['shards'])} worker shards "
                             f"{state['shards']}; resume with that env.workers")
        shape = [self.num_envs, self.num_agents, *self.targets.shape[1:2], *self.obstacles.shape[1:2]]
        # states written before scenarios existed are exploration's, its arrays among the env's
        scenario = state.get("scenario_name", "exploration")
        if (not self.resumable or state.get("backend") != self.backend or list(state.get("shape", [])) != shape
                or scenario != self.scenario.name):
            raise ValueError(
                f"saved environment state ({state.get('backend')}, {scenario}, envs/agents/targets/rocks "
                f"{state.get('shape')}) does not fit this {self.backend} environment ({self.scenario.name}, {shape})"
            )
        self.scenario.load_state_dict(state.get("scenario", state["arrays"]))
        dev = self.device
        for name in _STATE_ARRAYS:
            setattr(self, name, restored(state["arrays"][name], dev))
        if self.raster is not None:
            self._rock_grid = restored(state["arrays"]["rock_grid"], dev)
            self._target_count = restored(state["arrays"]["target_count"], dev)
        self._stats = {k: restored(v, dev) for k, v in state["stats"].items()}
        self.layouts = [
            None if lay is None else Layout(lay["map_size"], lay["agents"].numpy(), lay["targets"].numpy(),
                                            lay["obstacles"].numpy())
            for lay in state["layouts"]
        ]
        for rng, rng_state in zip(self._rngs, state["rngs"], strict=True):
            rng.bit_generator.state = rng_state
        # states written before noise was drawn per environment hold one stream: its first env keeps it
        for rng, rng_state in zip(self._noise_rngs, state.get("noise_rngs", [state.get("noise_rng")]), strict=False):
            rng.bit_generator.state = rng_state
        self.memory.load_state_dict(state["memory"])
        self.faults.load_state_dict(state.get("faults"))
        self._started = bool(state["started"])

    # ----------------------------------------------------------------- episodes
    def _start_episodes(self, env_ids: np.ndarray, layouts: list[Layout] | None = None) -> None:
        scenario = self.scenario
        for j, i in enumerate(env_ids):
            if layouts is not None:
                layout = scenario.adapt_layout(layouts[j])
            else:
                layout = scenario.sample_layout(self.generators[i], self._rngs[i])
            self._load_layout(int(i), layout)
        for k in self._stats:
            self._stats[k][env_ids] = 0.0
        self.step_count[env_ids] = 0
        self.memory.reset(np.asarray(env_ids), self.positions, self.targets, self.targets_valid)
        self.faults.reset(np.asarray(env_ids))
        if self.raster is not None:
            ids = np.asarray(env_ids)
            self._rock_grid[ids] = self.raster.rects(self.obstacles[ids], self.obstacles_valid[ids])
            radius = self.cfg.target_radius
            self._target_count[ids] = self.raster.discs(self.targets[ids], self.targets_alive[ids], radius)
        self._initialize_episodes(np.asarray(env_ids))
        scenario.initialize_episodes(self, np.asarray(env_ids), self._stats)  # after the backend placed the rovers

    def _load_layout(self, i: int, layout: Layout) -> None:
        n_t, n_k = len(layout.targets), len(layout.obstacles)
        if n_t > self.targets.shape[1] or n_k > self.obstacles.shape[1]:
            raise ValueError(
                f"layout has {n_t} targets and {n_k} rocks; this environment holds at most "
                f"{self.targets.shape[1]} and {self.obstacles.shape[1]}"
            )
        if len(layout.agents) != self.num_agents:
            raise ValueError(f"layout has {len(layout.agents)} rovers, env.num_agents is {self.num_agents}")
        self.layouts[i] = layout
        self.positions[i] = on(np.asarray(layout.agents, dtype=np.float64), self.device)
        self.scenario.load_layout(i, layout)
        self.obstacles[i] = 0.0
        self.obstacles[i, :n_k] = on(np.asarray(layout.obstacles, dtype=np.float64), self.device)
        self.obstacles_valid[i] = False
        self.obstacles_valid[i, :n_k] = True

    def set_layout(self, i: int, layout: Layout) -> None:
        """Start environment ``i`` on a given layout (tests, inspection, cross-backend replays)."""
        self._start_episodes(np.array([i]), [layout])
        self._started = True

    def _check_actions(self, actions: np.ndarray) -> np.ndarray:
        if self.device is None:
            actions = np.asarray(actions, dtype=np.float64)
        else:  # a tensor stays where it is (a host array moves to the device)
            import torch

            actions = torch.as_tensor(actions, dtype=torch.float64, device=self.device)
        expected = (self.num_envs, self.num_agents, 2)
        if tuple(actions.shape) != expected:
            raise ValueError(f"actions must have shape {expected} (envs, agents, dx/dy), got {tuple(actions.shape)}")
        if not bool(self.xp.all(self.xp.isfinite(actions))):
            raise ValueError("actions contain NaN or inf")
        return actions

    # ----------------------------------------------------------------- backend hooks
    def _initialize_episodes(self, env_ids: np.ndarray) -> None:
        """Called after new layouts are loaded into the arrays for ``env_ids``."""

    def _apply_guidance(self, actions: np.ndarray) -> GuidanceOutcome:
        """Move every rover for one guidance step; ``actions`` are already clipped."""
        raise NotImplementedError

    def _on_targets_collected(self, collected: np.ndarray) -> None:
        """Called with [E, T] bool after targets were collected (e.g. to hide markers)."""

    def _scan_lidar(self) -> np.ndarray:
        """Hit distances [E, N, 3, B]; analytic by default."""
        return lidar_scan(
            self.positions, self.targets, self.targets_alive, self.obstacles, self.obstacles_valid,
            self.map_size, self.cfg.rover_radius, self.cfg.target_radius, self.cfg.lidar_beams, self.cfg.lidar_range,
        )

    def _observe_grid(self) -> np.ndarray:
        """Occupancy [E, 3, H, W] uint8; analytic raster by default."""
        e = self.num_envs
        grid = zeros((e, 3, *self.raster.shape), np.uint8, self.device)
        everyone = zeros((e, self.num_agents), bool, self.device) | True
        grid[:, 0] = self.raster.discs(self.positions, everyone, self.cfg.rover_radius) > 0
        grid[:, 1] = self._target_count > 0
        grid[:, 2] = self._rock_grid
        return grid
