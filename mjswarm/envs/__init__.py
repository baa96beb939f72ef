"""Environments: one batched interface, several backends."""

from __future__ import annotations

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import GuidanceOutcome, Observation, StepResult, SwarmEnv

BACKENDS = ("kinematic", "mujoco")


def make_env(cfg: EnvConfig, autoreset: bool = True) -> SwarmEnv:
    """Build the batched environment for ``cfg.backend``."""
    if cfg.backend == "kinematic":
        from mjswarm.envs.kinematic import KinematicSwarmEnv

        return KinematicSwarmEnv(cfg, autoreset=autoreset)
    if cfg.backend == "mujoco":
        from mjswarm.envs.mujoco import MujocoSwarmEnv

        return MujocoSwarmEnv(cfg, autoreset=autoreset)
    raise ValueError(f"env.backend: {cfg.backend!r} is not one of {list(BACKENDS)}")


__all__ = ["BACKENDS", "EnvConfig", "GuidanceOutcome", "Observation", "StepResult", "SwarmEnv", "make_env"]
