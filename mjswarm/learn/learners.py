"""The learners by name (``algo.name``) and what the trainer asks of each.

A learner owns its networks, its optimisers, its collect / update step, its checkpoint state and the actor it
exports. The trainer (``mjswarm/learn/trainer.py``) runs any of them through ``Learner`` below: budgets,
checkpoints, resume, worker restarts, signals, metrics and videos are the trainer's, the same for all.

Adding an algorithm: a module with its learner class, its config dataclass (torch-free, so that configs
validate without importing torch) and one ``register_learner`` line; tests/test_learners.py registers a toy
learner that way and trains it through ``mjswarm-train``.
"""

from __future__ import annotations

from typing import Any, ClassVar, Protocol

import torch
from torch import nn

from mjswarm.config import LEARNER_CONFIGS, LearnerSettings
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import Observation, SwarmEnv
from mjswarm.learn.ppo import PPO

__all__ = ["LEARNERS", "Learner", "learner_type", "register_learner"]


class Learner(Protocol):
    """One learning algorithm as the trainer runs it."""

    update_stats: ClassVar[tuple[str, ...]]
    """What ``update`` reports that metrics.csv keeps (its columns, in order, after the episode metrics)."""
    actor: nn.Module
    """The network a run exports (RUN/policy.pt) and deploys: ``actor.dist(policy_input [B, N, D])`` is the action
    distribution, a torch Distribution over [B, N, 2]."""

    def __init__(self, cfg: Any, env_cfg: EnvConfig, device: torch.device | str = "cpu", seed: int = 0) -> None: ...

    @staticmethod
    def build_actor(cfg: Any, env_cfg: EnvConfig) -> nn.Module:
        """A fresh actor of this config: what a policy file's weights load into."""
        ...

    def set_progress(self, fraction_done: float) -> None:
        """Called before each iteration with the fraction of the budget done (learning-rate schedules)."""
        ...

    def collect(self, env: SwarmEnv, obs: Observation, steps: int) -> tuple[Any, Observation, list[dict]]:
        """``steps`` env steps from ``obs``: (the batch ``update`` takes, the next observation, the episodes that
        finished, each a dict of the env's episode metrics)."""
        ...

    def update(self, batch: Any) -> dict[str, float]:
        """Learn from one batch; returns at least ``update_stats``. Raises NonFiniteLossError (mjswarm.learn.ppo)
        instead of applying a non-finite step."""
        ...

    def init_from(self, data: dict[str, Any]) -> None:
        """Fine-tuning (``train.init_from``): start from another run's checkpoint or policy file (loaded data)."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Everything a bit-identical resume needs: weights, optimiser states, RNG states (plain tensors)."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


LEARNERS: dict[str, type[Learner]] = {"mappo": PPO, "ippo": PPO}
"""The learner class of each ``algo.name``; ``mjswarm.config.LEARNER_CONFIGS`` holds their config sections."""


def learner_type(name: str) -> type[Learner]:
    """The learner registered as ``name`` (ValueError naming the allowed values)."""
    try:
        return LEARNERS[name]
    except KeyError:
        raise ValueError(f"algo.name: {name!r} is not one of {sorted(LEARNERS)}") from None


def register_learner(name: str, config: type[LearnerSettings], learner: type[Learner]) -> None:
    """Make ``algo.name: <name>`` train ``learner`` with its section read as ``config`` (a dataclass whose ``name``
    field defaults to ``name``)."""
    if name in LEARNERS or name in LEARNER_CONFIGS:
        raise ValueError(f"algo.name: a learner named {name!r} is registered already")
    if getattr(config(), "name", None) != name:
        raise ValueError(f"{config.__name__}.name must default to {name!r}, the name it is registered under")
    LEARNER_CONFIGS[name] = config
    LEARNERS[name] = learner
