"""Policies to record: a checkpoint or run directory, or the ``random`` / ``zero`` baselines."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mjswarm.envs.core import Observation


class ZeroPolicy:
    """Every rover stays where it is."""

    def act(self, obs: Observation, deterministic: bool = True) -> np.ndarray:
        e, n = obs.lidar.shape[:2]
        return np.zeros((e, n, 2), dtype=np.float32)


class UniformPolicy:
    """Uniform random guidance in [-max_action, max_action]^2, seeded."""

    def __init__(self, max_action: float, seed: int = 0) -> None:
        self.max_action = max_action
        self.rng = np.random.default_rng(seed)

    def act(self, obs: Observation, deterministic: bool = True) -> np.ndarray:
        e, n = obs.lidar.shape[:2]
        return self.rng.uniform(-self.max_action, self.max_action, (e, n, 2)).astype(np.float32)


def load_named_policy(name: str | Path, max_action: float = 2.0, seed: int = 0):
    """(policy, config or None): ``random``, ``zero``, or a checkpoint / run directory (its config too).

    Raises FileNotFoundError for a path that does not exist, and the learner's CheckpointError for
    a file that is not a usable checkpoint.
    """
    if str(name) == "random":
        return UniformPolicy(max_action, seed), None
    if str(name) == "zero":
        return ZeroPolicy(), None
    path = Path(name)
    if not path.exists():
        raise FileNotFoundError(
            f"checkpoint {str(path)!r} does not exist: pass a run directory (RUN/checkpoints/*.pt), "
            "a .pt file, or --policy random|zero"
        )
    from mjswarm.learn.policy import load_policy  # torch: only when a checkpoint is asked for

    policy = load_policy(path)
    return policy, policy.config
