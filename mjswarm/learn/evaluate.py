"""Evaluation of a policy: per-episode statistics and the recorded episodes (``record.episode``).

``evaluate(policy, env_cfg, episodes, seed)`` runs ``episodes`` episodes (batched, no
auto-reset), with any number of rovers: the actor is per-rover. A policy is anything with
``act(obs, deterministic) -> actions [E, N, 2]`` (``learn.policy.Policy``, the scripted ones of
``mjswarm.policies``); a privileged one (``bind(env)``, the planner) is bound to each env built here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import Observation
from mjswarm.envs.features import as_seen_by
from mjswarm.policies import bind_env
from mjswarm.record.episode import EpisodeRecord, rollout
from mjswarm.scenarios import scenario_type
from mjswarm.stats import mean_ci95  # the one statistics module; re-exported for callers of this one


def eval_metrics(scenario: str) -> tuple[str, ...]:
    """Per-episode metrics of the eval table of ``scenario``: its primary metric, then the collisions, return,
    length and physics resets (MuJoCo resets of diverged physics, 0 or 1)."""
    return (scenario_type(scenario).primary, "agent_collisions", "obstacle_collisions", "return", "length",
            "physics_resets")


METRICS = eval_metrics("exploration")
"""The eval table's metrics for the thesis task."""


class ActsOnObservations(Protocol):
    def act(self, obs: Observation, deterministic: bool = True) -> np.ndarray: ...


@dataclass
class EvalResult:
    records: list[dict] = field(default_factory=list)
    """One dict per episode: episode and its statistics (return, length, the scenario's metrics, collisions)."""
    trajectories: list[EpisodeRecord] = field(default_factory=list)
    """The episodes as recorded (``record.episode.rollout``), when ``evaluate(trajectories=True)``."""
    scenario: str = "exploration"
    """The scenario the episodes ran (which metrics the records hold)."""

    def summary(self) -> dict[str, dict[str, float]]:
        """Mean and 95% CI of the eval table's metrics, then of the scenario's other metrics."""
        table = eval_metrics(self.scenario)
        out = {}
        for key in (*table, *(k for k in scenario_type(self.scenario).metrics if k not in table)):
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
    result = EvalResult(scenario=env_cfg.scenario)
    done_total = 0
    chunk = 0
    while done_total < episodes:
        e = min(batch, episodes - done_total)
        # episodes are recorded from host arrays: a device-resident state steps value for value as the host
        # state (tests/test_warp_backend.py), so the evaluation runs the same episodes on the host's
        cfg = dataclasses.replace(env_cfg, num_envs=e, occupancy_grid=False, device="host")
        env = make_env(cfg, autoreset=False)
        bind_env(policy, env)
        try:
            records = rollout(env, lambda obs: policy.act(obs, deterministic=deterministic), seed + 7919 * chunk,
                              max_steps=cfg.max_steps + 1)  # the step limit ends every episode
        finally:
            env.close()
        for i, rec in enumerate(records):
            if not rec.stats:
                raise RuntimeError(f"evaluation episode {done_total + i} did not end within env.max_steps")
            result.records.append({"episode": done_total + i, **rec.stats})
            if trajectories:
                result.trajectories.append(rec)
        done_total += e
        chunk += 1
    return result
