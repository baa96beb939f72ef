"""One recorded episode as arrays: what the video, the MCAP log and the figures are drawn from.

Recording is backend-agnostic: it only reads the shared ``SwarmEnv`` state, so a kinematic
and a mujoco episode give the same record and are replayed the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import Observation, SwarmEnv
from mjswarm.layout import Layout

Actor = Callable[[Observation], np.ndarray]


@dataclass
class EpisodeRecord:
    """States at steps 0..T (index 0 = after reset) and per-step outcomes for steps 1..T."""

    layout: Layout
    positions: np.ndarray
    """[T+1, N, 2] rover centres."""
    alive: np.ndarray
    """[T+1, M] bool: layout target m is still uncollected."""
    lidar: np.ndarray
    """[T+1, N, 3 * B] normalised readings (agents | targets | obstacles)."""
    rewards: np.ndarray
    """[T, N]."""
    found: np.ndarray
    """[T, N] targets each rover collected at that step."""
    collided: np.ndarray
    """[T, N] bool."""
    agent_collisions: np.ndarray
    """[T] touching rover pairs."""
    obstacle_collisions: np.ndarray
    """[T] rovers that hit a rock or wall."""
    actions: np.ndarray | None = None
    """[T, N, 2] guidance actions as given (before clipping)."""
    terminated: np.ndarray | None = None
    """[T] bool: every reachable target was collected at that step."""
    truncated: np.ndarray | None = None
    """[T] bool: the step limit (or a physics reset) ended the episode at that step."""
    physics_reset: np.ndarray | None = None
    """[T] bool: the physics diverged at that step (the environment was reset; MuJoCo backend)."""
    reset_reasons: list[str] = field(default_factory=list)
    """Why, for each step where ``physics_reset`` is set."""
    params: dict = field(default_factory=dict)
    """rover_radius, target_radius, lidar_beams, lidar_range, max_steps, guidance_period, backend, ..."""
    seed: int = 0

    @property
    def steps(self) -> int:
        return len(self.rewards)

    @property
    def num_agents(self) -> int:
        return self.positions.shape[1]

    @property
    def total_targets(self) -> int:
        return self.alive.shape[1]

    def found_by(self, t: int) -> int:
        """Targets collected in steps 1..t."""
        return int(self.total_targets - self.alive[t].sum())

    def time(self, t: int) -> float:
        """Simulation time of state ``t`` in seconds (step x guidance period)."""
        return t * float(self.params.get("guidance_period", 0.5))

    def headings(self) -> np.ndarray:
        """[T+1, N] heading (rad) of each rover: its last move's direction; at first, away from the swarm centre."""
        pos = self.positions
        out = np.empty(pos.shape[:2])
        d0 = pos[0] - pos[0].mean(axis=0)
        out[0] = np.arctan2(d0[:, 1], d0[:, 0])
        for t in range(1, len(pos)):
            d = pos[t] - pos[t - 1]
            moved = np.hypot(d[:, 0], d[:, 1]) > 1e-6
            out[t] = np.where(moved, np.arctan2(d[:, 1], d[:, 0]), out[t - 1])
        return out

    def scan(self, t: int, rover: int) -> np.ndarray:
        """[3, B] hit distances in metres of ``rover`` at state ``t`` (range = nothing hit)."""
        beams = int(self.params["lidar_beams"])
        return self.lidar[t, rover].reshape(3, beams) * float(self.params["lidar_range"])


def episode_params(cfg: EnvConfig) -> dict:
    """The settings a replay needs, as plain data."""
    m = cfg.mujoco
    return {
        "backend": cfg.backend,
        "rover_radius": cfg.rover_radius,
        "target_radius": cfg.target_radius,
        "collision_radius": cfg.collision_radius,
        "lidar_beams": cfg.lidar_beams,
        "lidar_range": cfg.lidar_range,
        "max_action": cfg.max_action,
        "reward_type": cfg.reward_type,
        "collision_weight": cfg.collision_weight,
        "max_steps": cfg.max_steps,
        "guidance_period": m.guidance_period,
        "rock_height": m.rock_height,
        "wall_thickness": m.wall_thickness,
        "marker_height": m.marker_height,
        "beam_height": m.beam_height,
        "rover": m.rover,
    }


def run_episode(env: SwarmEnv, act: Actor, seed: int, max_steps: int | None = None,
                env_index: int = 0) -> EpisodeRecord:
    """Reset ``env`` (autoreset off) with ``seed`` and record environment ``env_index`` until it is done."""
    if env.autoreset:
        raise ValueError("run_episode needs an environment built with autoreset=False")
    obs = env.reset(seed)
    i = env_index
    m = len(env.layouts[i].targets)
    limit = env.cfg.max_steps if max_steps is None else max_steps
    pos, alive, lidar = [obs.positions[i].copy()], [env.targets_alive[i, :m].copy()], [obs.lidar[i].copy()]
    rew, found, coll, pairs, hits, acts, term, trunc, resets, reasons = [], [], [], [], [], [], [], [], [], []
    for _ in range(limit):
        actions = np.asarray(act(obs), dtype=np.float64)
        result = env.step(actions)
        acts.append(actions[i].copy())
        term.append(bool(result.terminated[i]))
        trunc.append(bool(result.truncated[i]))
        resets.append(bool(result.info["physics_reset"][i]))
        if resets[-1]:
            reasons.append(getattr(env, "last_unstable_reasons", [""] * (i + 1))[i] or "unknown")
        obs = result.obs
        pos.append(obs.positions[i].copy())
        alive.append(env.targets_alive[i, :m].copy())
        lidar.append(obs.lidar[i].copy())
        rew.append(result.rewards[i].copy())
        found.append(result.info["found"][i].copy())
        coll.append(result.info["collided"][i].copy())
        pairs.append(result.info["agent_collisions"][i])
        hits.append(result.info["obstacle_collisions"][i])
        if result.done[i]:
            break
    n = env.num_agents
    return EpisodeRecord(
        layout=env.layouts[i],
        positions=np.asarray(pos, dtype=np.float64),
        alive=np.asarray(alive, dtype=bool),
        lidar=np.asarray(lidar, dtype=np.float32),
        rewards=np.asarray(rew, dtype=np.float32).reshape(-1, n),
        found=np.asarray(found, dtype=np.int64).reshape(-1, n),
        collided=np.asarray(coll, dtype=bool).reshape(-1, n),
        agent_collisions=np.asarray(pairs, dtype=np.int64),
        obstacle_collisions=np.asarray(hits, dtype=np.int64),
        actions=np.asarray(acts, dtype=np.float64).reshape(-1, n, 2),
        terminated=np.asarray(term, dtype=bool),
        truncated=np.asarray(trunc, dtype=bool),
        physics_reset=np.asarray(resets, dtype=bool),
        reset_reasons=reasons,
        params=episode_params(env.cfg),
        seed=seed,
    )

