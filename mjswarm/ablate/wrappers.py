"""The ``wrappers.*`` keys of a grid: evaluation-time changes that are no config field."""

from __future__ import annotations

from dataclasses import dataclass

from mjswarm.envs.core import SwarmEnv
from mjswarm.envs.latency import ActionLatency
from mjswarm.typedconfig import require


@dataclass
class WrapperConfig:
    """Layers put around the evaluation environment, innermost first."""

    action_latency: int = 0
    """Guidance actions reach the rovers this many steps late (0: no latency)."""

    def validate(self) -> None:
        require(self.action_latency >= 0, "wrappers.action_latency", f"must be >= 0, got {self.action_latency}")


def wrap(env: SwarmEnv, cfg: WrapperConfig) -> SwarmEnv | ActionLatency:
    """The environment with every configured layer around it."""
    cfg.validate()
    if cfg.action_latency > 0:
        return ActionLatency(env, cfg.action_latency)
    return env
