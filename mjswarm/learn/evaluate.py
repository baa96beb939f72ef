"""Evaluation of a policy: per-episode records and per-step trajectories.

``evaluate(policy, env_cfg, episodes, seed)`` runs ``episodes`` episodes (batched, no
auto-reset), with any number of rovers: the actor is per-rover. A policy is anything with
``act(obs, deterministic) -> actions [E, N, 2]`` (``learn.policy.Policy``, the scripted ones of
``mjswarm.policies``); a privileged one (``bind(env)``, the planner) is bound to each env built here.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import Observation
from mjswarm.envs.features import as_seen_by
from mjswarm.policies import bind_env

METRICS = ("targets_explored", "agent_collisions", "obstacle_collisions", "return", "length", "physics_resets")
"""Per-episode metrics of the eval table and summary (physics_resets: MuJoCo resets of diverged physics, 0 or 1)."""

# two-sided 95% Student t critical values for df = 1..30 (beyond: normal 1.96)
_T95 = (
    12.706,
    4.303,
    3.182,
    2.776,
    2.571,
    2.447,
    2.365,
    2.306,
    2.262,
    2.228,
    2.201,
    2.179,
    2.160,
    2.145,
    2.131,
    2.120,
    2.110,
    2.101,
    2.093,
    2.086,
    2.080,
    2.074,
    2.069,
    2.064,
    2.060,
    2.056,
    2.052,
    2.048,
    2.045,
    2.042,
)


class ActsOnObservations(Protocol):
    def act(self, obs: Observation, deterministic: bool = True) -> np.ndarray: ...


def mean_ci95(values: list[float] | np.ndarray) -> tuple[float, float]:
    """Mean and half-width of its 95% confidence interval (Student t)."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return float("nan"), float("nan")
    if x.size == 1:
        return float(x[0]), float("nan")
    t = _T95[x.size - 2] if x.size - 1 <= len(_T95) else 1.96
    return float(x.mean()), float(t * x.std(ddof=1) / math.sqrt(x.size))


@dataclass
class Trajectory:
    """One episode: rover positions per step, and the world it ran in."""

    positions: np.ndarray
    """[T + 1, N, 2] rover centres, the start included."""
    targets: np.ndarray
    """[M, 2] target centres at the start."""
    collected: np.ndarray
    """[M] bool: collected during the episode."""
    obstacles: np.ndarray
    """[K, 4] rocks (xmin, ymin, xmax, ymax)."""
    map_size: tuple[float, float]


@dataclass
class EvalResult:
    records: list[dict] = field(default_factory=list)
    """One dict per episode: episode, targets_explored, reachable_targets, total_targets, collisions, return, length."""
    trajectories: list[Trajectory] = field(default_factory=list)

    def summary(self) -> dict[str, dict[str, float]]:
        out = {}
        for key in (*METRICS, "reachable_targets", "total_targets"):
            mean, ci = mean_ci95([r[key] for r in self.records])
            out[key] = {"mean": mean, "ci95": ci}
        return out


def evaluate(
    policy: ActsOnObservations,
    env_cfg: EnvConfig,
    episodes: int,
    seed: int = 0,
    deterministic: bool = True,
    batch: int = 16,
    trajectories: bool = True,
) -> EvalResult:
    """Run ``episodes`` episodes of ``policy``; the same seed gives the same episodes."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    env_cfg = as_seen_by(policy, env_cfg)
    result = EvalResult()
    done_total = 0
    chunk = 0
    while done_total < episodes:
        e = min(batch, episodes - done_total)
        cfg = dataclasses.replace(env_cfg, num_envs=e, occupancy_grid=False)
        env = make_env(cfg, autoreset=False)
        bind_env(policy, env)
        try:
            obs = env.reset(seed + 7919 * chunk)
            path = [obs.positions.copy()]
            start_targets = env.targets.copy()
            valid = env.targets_valid.copy()
            obstacles, obstacles_valid = env.obstacles.copy(), env.obstacles_valid.copy()
            finished = np.zeros(e, dtype=bool)
            length = np.zeros(e, dtype=np.int64)
            records: list[dict | None] = [None] * e
            collected = np.zeros_like(valid)
            while not finished.all():
                res = env.step(policy.act(obs, deterministic=deterministic))
                obs = res.obs
                path.append(obs.positions.copy())
                length[~finished] += 1
                collected[~finished] |= valid[~finished] & ~env.targets_alive[~finished]
                ep = res.info["episode"]
                if ep is not None:
                    for i in np.flatnonzero(ep["done"] & ~finished):
                        records[i] = {k: float(v[i]) for k, v in ep.items() if k != "done"}
                    finished |= ep["done"]
            for i in range(e):
                rec = {"episode": done_total + i, **records[i]}
                result.records.append(rec)
                if trajectories:
                    traj = np.stack(path)[: length[i] + 1, i]
                    result.trajectories.append(
                        Trajectory(
                            traj,
                            start_targets[i][valid[i]],
                            collected[i][valid[i]],
                            obstacles[i][obstacles_valid[i]],
                            env.map_size,
                        )
                    )
        finally:
            env.close()
        done_total += e
        chunk += 1
    return result
