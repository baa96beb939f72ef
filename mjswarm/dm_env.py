"""dm_env view of one swarm: the interface dm-control's users and Acme train on.

    from mjswarm.dm_env import environment
    env = environment(task="thesis_rich", seed=0)          # or EnvConfig fields: environment(num_agents=3)
    timestep = env.reset()                                 # FIRST: observation, reward and discount None
    while not timestep.last():
        timestep = env.step(policy(timestep.observation))  # actions [N, 2] within action_spec()

All rovers act together (a joint action [N, 2]) and each gets its own reward (``reward_spec`` [N]). Observations
are a dict: ``policy_input`` [N, 3B + F] (LIDAR, then ``env.features``: what mjswarm's actors see), ``positions``
[N, 2] and, where the environment computes one, the critic's occupancy ``grid``. An episode ends in termination
(discount 0: every target found) or truncation at ``max_steps`` (discount 1); ``step`` after the last step starts
the next episode, as dm_env prescribes. Episode seeds come from ``seed`` (None: drawn from the OS).
"""

from __future__ import annotations

from typing import Any

import dm_env
import numpy as np
from dm_env import specs

from mjswarm.envs.config import EnvConfig
from mjswarm.gym_env import one_swarm, policy_input_box

__all__ = ["SwarmEnvironment", "environment"]


class SwarmEnvironment(dm_env.Environment):
    """One swarm, one episode at a time, through ``dm_env.Environment``."""

    def __init__(self, config: EnvConfig | dict[str, Any] | None = None, task: str | None = None,
                 seed: int | None = None, **fields: Any) -> None:
        self.cfg, self.swarm = one_swarm(config, fields, task)
        self._rng = np.random.default_rng(seed)
        self._done = True  # the first step() resets, as after a LAST step
        box = policy_input_box(self.cfg, self.cfg.num_agents)
        n = self.cfg.num_agents
        self._observation_spec = {
            "policy_input": specs.BoundedArray(box.shape, np.float32, box.low, box.high, "policy_input"),
            "positions": specs.Array((n, 2), np.float32, "positions"),
        }
        grid = self.swarm.grid_shape  # None: this environment computes no critic grid
        if grid is not None:
            self._observation_spec["grid"] = specs.BoundedArray(grid, np.float32, 0.0, 1.0, "grid")
        self._action_spec = specs.BoundedArray((n, 2), np.float64, -self.cfg.max_action, self.cfg.max_action,
                                               "guidance")

    def reset(self) -> dm_env.TimeStep:
        obs = self.swarm.reset(int(self._rng.integers(2**31)))
        self._done = False
        return dm_env.restart(self._observation(obs))

    def step(self, action: np.ndarray) -> dm_env.TimeStep:
        if self._done:
            return self.reset()
        result = self.swarm.step(np.asarray(action, dtype=np.float64).reshape(1, self.cfg.num_agents, 2))
        obs, reward = self._observation(result.obs), result.rewards[0].astype(np.float64)
        if result.terminated[0]:
            self._done = True
            return dm_env.termination(reward, obs)
        if result.truncated[0]:
            self._done = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def _observation(self, obs: Any) -> dict[str, np.ndarray]:
        out = {"policy_input": obs.policy_input()[0].astype(np.float32),
               "positions": obs.positions[0].astype(np.float32)}
        if "grid" in self._observation_spec:
            out["grid"] = obs.grid[0].astype(np.float32)
        return out

    def observation_spec(self) -> dict[str, specs.Array]:
        return self._observation_spec

    def action_spec(self) -> specs.BoundedArray:
        return self._action_spec

    def reward_spec(self) -> specs.Array:
        return specs.Array((self.cfg.num_agents,), np.float64, "rewards")

    def discount_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((), np.float64, 0.0, 1.0, "discount")

    def close(self) -> None:
        self.swarm.close()


def environment(task: str | None = None, seed: int | None = None, **fields: Any) -> SwarmEnvironment:
    """The dm_env environment over one swarm: a named task's environment (``mjswarm-tasks``; default: the
    environment defaults), keyword arguments as ``EnvConfig`` fields over it (sections as dicts)."""
    return SwarmEnvironment(None, task, seed, **fields)
