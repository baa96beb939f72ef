"""Deterministic evaluation episodes, one record per episode.

Episodes run in rounds of ``num_envs`` environments without auto-reset; round ``r`` resets
with seed ``seed + r``, so every cell of a grid sees the same layouts for the same budgets.
An environment's statistics are taken the first step it is done.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from mjswarm.envs.core import EPISODE_KEYS, Observation

Act = Callable[[Observation], np.ndarray]


def run_episodes(env: Any, act: Act, episodes: int, seed: int) -> list[dict[str, float]]:
    """Run ``episodes`` episodes of ``act`` on a batched env built with ``autoreset=False``."""
    if getattr(env, "autoreset", False):
        raise ValueError("run_episodes needs an environment built with autoreset=False")
    records: list[dict[str, float]] = []
    rounds = -(-episodes // env.num_envs)
    for r in range(rounds):
        obs = env.reset(seed + r)
        finished = np.zeros(env.num_envs, dtype=bool)
        stats: list[dict[str, float] | None] = [None] * env.num_envs
        for _ in range(env.cfg.max_steps):
            result = env.step(act(obs))
            episode = result.info["episode"]
            if episode is not None:
                for e in np.flatnonzero(episode["done"] & ~finished):
                    stats[e] = {k: float(episode[k][e]) for k in EPISODE_KEYS}
                    stats[e].update(round=float(r), env=float(e))
                finished |= episode["done"]
            if finished.all():
                break
            obs = result.obs
        if not finished.all():
            raise RuntimeError(f"round {r}: environments {np.flatnonzero(~finished).tolist()} never finished")
        records.extend(s for s in stats if s is not None)
    return records[:episodes]
