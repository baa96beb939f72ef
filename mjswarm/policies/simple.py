"""The two trivial references: uniform random guidance (the ONE random policy) and standing still."""

from __future__ import annotations

import numpy as np

from mjswarm.envs.core import Observation


class RandomPolicy:
    """Uniform random guidance in [-max_action, max_action]^2, seeded (the thesis's random baseline)."""

    def __init__(self, max_action: float = 2.0, seed: int = 0) -> None:
        self.max_action = max_action
        self.rng = np.random.default_rng(seed)

    def act(self, obs: Observation, deterministic: bool = True) -> np.ndarray:
        """Actions [E, N, 2]; ``deterministic`` does not apply (random is the point)."""
        e, n = obs.lidar.shape[:2]
        return self.rng.uniform(-self.max_action, self.max_action, (e, n, 2)).astype(np.float32)


class ZeroPolicy:
    """Every rover stays where it is."""

    def act(self, obs: Observation, deterministic: bool = True) -> np.ndarray:
        e, n = obs.lidar.shape[:2]
        return np.zeros((e, n, 2), dtype=np.float32)
