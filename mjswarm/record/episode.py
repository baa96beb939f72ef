"""One recorded episode as arrays, and the one rollout loop that records it: what evaluation, the video,
the MCAP log, ``mjswarm-inspect`` and the figures read.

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
from mjswarm.scenarios import scenario_type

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
    stats: dict = field(default_factory=dict)
    """The episode's statistics as the environment reports them when it ends (return, length, the scenario's
    metrics, collisions); empty when the recording stopped first (``max_steps``)."""
    headline: str | None = None
    """The episode's result in words (the scenario's ``headline``), for figure titles."""

    @property
    def steps(self) -> int:
        return len(self.rewards)

    @property
    def num_agents(self) -> int:
        return self.positions.shape[1]

    @property
    def total_targets(self) -> int:
        return self.alive.shape[1]

    @property
    def collected(self) -> np.ndarray:
        """[M] bool: layout target m was collected during the episode."""
        return ~self.alive[-1]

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


def rollout(env: SwarmEnv, act: Actor, seed: int, max_steps: int | None = None) -> list[EpisodeRecord]:
    """The one rollout loop: reset ``env`` (autoreset off) with ``seed`` and record every one of its
    environments until each is done (or ``max_steps`` steps); one record per environment.

    Evaluation, recording (videos, MCAP), inspection and the figures all read these records."""
    if env.autoreset:
        raise ValueError("recording an episode needs an environment built with autoreset=False")
    obs = env.reset(seed)
    e, n = env.num_envs, env.num_agents
    layouts = getattr(env, "layouts", None)  # a worker pool keeps the arrays only
    valid = None
    if layouts is None:
        valid, rocks = env.targets_valid.copy(), env.obstacles_valid.copy()
        layouts = [Layout(env.map_size, obs.positions[i], env.targets[i][valid[i]], env.obstacles[i][rocks[i]])
                   for i in range(e)]
    limit = env.cfg.max_steps if max_steps is None else max_steps
    pos, alive, lidar = [obs.positions.copy()], [env.targets_alive.copy()], [obs.lidar.copy()]
    rew, found, coll, pairs, hits, acts, term, trunc, resets = [], [], [], [], [], [], [], [], []
    reasons: list[list[str]] = [[] for _ in range(e)]
    stats: list[dict] = [{} for _ in range(e)]
    length = np.zeros(e, dtype=np.int64)
    done = np.zeros(e, dtype=bool)
    for _ in range(limit):
        actions = np.asarray(act(obs), dtype=np.float64)
        result = env.step(actions)
        live = ~done
        length[live] += 1
        acts.append(actions.copy())
        term.append(np.asarray(result.terminated, dtype=bool).copy())
        trunc.append(np.asarray(result.truncated, dtype=bool).copy())
        resets.append(np.asarray(result.info["physics_reset"], dtype=bool).copy())
        for i in np.flatnonzero(resets[-1] & live):
            reasons[i].append(getattr(env, "last_unstable_reasons", [""] * e)[i] or "unknown")
        obs = result.obs
        pos.append(obs.positions.copy())
        alive.append(env.targets_alive.copy())
        lidar.append(obs.lidar.copy())
        rew.append(result.rewards.copy())
        found.append(result.info["found"].copy())
        coll.append(result.info["collided"].copy())
        pairs.append(np.asarray(result.info["agent_collisions"]).copy())
        hits.append(np.asarray(result.info["obstacle_collisions"]).copy())
        ep = result.info["episode"]
        if ep is not None:
            for i in np.flatnonzero(ep["done"] & live):
                stats[i] = {k: float(v[i]) for k, v in ep.items() if k != "done"}
        done |= np.asarray(result.done, dtype=bool)
        if done.all():
            break
    params = episode_params(env.cfg)
    headline = scenario_type(env.cfg.scenario).headline

    def steps(rows: list, dtype, shape: tuple[int, ...] = ()) -> np.ndarray:
        return np.asarray(rows, dtype=dtype).reshape(-1, e, *shape)

    P, A, L = steps(pos, np.float64, (n, 2)), np.asarray(alive, dtype=bool), np.asarray(lidar, dtype=np.float32)
    R, F, C = steps(rew, np.float32, (n,)), steps(found, np.int64, (n,)), steps(coll, bool, (n,))
    AC, OC, U = steps(pairs, np.int64), steps(hits, np.int64), steps(acts, np.float64, (n, 2))
    TE, TR, PR = steps(term, bool), steps(trunc, bool), steps(resets, bool)
    records = []
    for i in range(e):
        t = int(length[i])
        m = len(layouts[i].targets)
        targets = A[: t + 1, i, :m] if valid is None else A[: t + 1, i][:, valid[i]]
        records.append(EpisodeRecord(
            layout=layouts[i], positions=P[: t + 1, i], alive=targets, lidar=L[: t + 1, i],
            rewards=R[:t, i], found=F[:t, i], collided=C[:t, i], agent_collisions=AC[:t, i],
            obstacle_collisions=OC[:t, i], actions=U[:t, i], terminated=TE[:t, i], truncated=TR[:t, i],
            physics_reset=PR[:t, i], reset_reasons=reasons[i], params=params, seed=seed, stats=stats[i],
            headline=headline(stats[i]) if stats[i] else None,
        ))
    return records


def run_episode(env: SwarmEnv, act: Actor, seed: int, max_steps: int | None = None,
                env_index: int = 0) -> EpisodeRecord:
    """Reset ``env`` (autoreset off) with ``seed`` and record environment ``env_index`` until it is done."""
    return rollout(env, act, seed, max_steps)[env_index]
