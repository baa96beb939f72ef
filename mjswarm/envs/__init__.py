"""Environments: one batched interface, several backends."""

from __future__ import annotations

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import GuidanceOutcome, Observation, StepResult, SwarmEnv

BACKENDS = ("kinematic", "mujoco", "warp")


def make_env(cfg: EnvConfig, autoreset: bool = True) -> SwarmEnv:
    """Build the batched environment for ``cfg.backend`` (with action latency if configured), in
    ``cfg.workers`` worker processes (or Ray actors, ``cfg.ray``) when that is more than one."""
    if cfg.workers > 1 or cfg.ray is not None:
        from mjswarm.envs.workers import WorkerPoolEnv

        return WorkerPoolEnv(cfg, autoreset=autoreset)  # type: ignore[return-value]
    if cfg.backend == "kinematic":
        from mjswarm.envs.kinematic import KinematicSwarmEnv

        env = KinematicSwarmEnv(cfg, autoreset=autoreset)
    elif cfg.backend == "mujoco":
        from mjswarm.envs.mujoco import MujocoSwarmEnv

        env = MujocoSwarmEnv(cfg, autoreset=autoreset)
    elif cfg.backend == "warp":
        from mjswarm.envs.warp_env import WarpSwarmEnv

        env = WarpSwarmEnv(cfg, autoreset=autoreset)
    else:
        raise ValueError(f"env.backend: {cfg.backend!r} is not one of {list(BACKENDS)}")
    if cfg.action_latency > 0:
        from mjswarm.envs.latency import ActionLatency

        return ActionLatency(env, cfg.action_latency)  # type: ignore[return-value]
    return env


__all__ = ["BACKENDS", "EnvConfig", "GuidanceOutcome", "Observation", "StepResult", "SwarmEnv", "make_env"]
