"""Rollout storage and the return / advantage estimators.

One slot per env step: per-rover policy inputs (LIDAR and features), positions, actions, log-probs and rewards, and the
shared occupancy grid stored *once per env step* as uint8 (never a float 4 x H x W per
agent-sample). Observations of truncated episodes (``info['final_obs']``) are kept for the
bootstrap ``V(final_obs)``.

The buffer lives where the environment's state does (``env.device``): NumPy arrays on the host, or torch tensors
on the device, where the estimators below run the same arithmetic (``mjswarm.arrays``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjswarm.arrays import copy, namespace, to_host, zeros
from mjswarm.envs.core import Observation


class RolloutBuffer:
    """T env steps x E environments x N rovers."""

    def __init__(
        self, steps: int, num_envs: int, num_agents: int, own_dim: int, grid_shape: tuple[int, ...] | None,
        memory_size: int = 0, device: Any = None,
    ) -> None:
        t, e, n = steps, num_envs, num_agents
        self.steps, self.num_envs, self.num_agents = t, e, n
        self.device = device
        """None: NumPy arrays; else the torch device of its tensors (the environment's ``env.device``)."""
        f32 = np.float32
        self.own = zeros((t, e, n, own_dim), f32, device)
        """What each rover's actor saw (``Observation.policy_input``)."""
        self.positions = zeros((t, e, n, 2), f32, device)
        self.grid = None if grid_shape is None else zeros((t, e, *grid_shape), np.uint8, device)
        self.actions = zeros((t, e, n, 2), f32, device)
        self.logp = zeros((t, e, n), f32, device)
        self.rewards = zeros((t, e, n), f32, device)
        self.terminated = zeros((t, e), bool, device)
        self.truncated = zeros((t, e), bool, device)
        self.memory = zeros((t, e, n, memory_size), f32, device) if memory_size else None
        """A recurrent actor's memory at the start of each step (after the reset where an episode starts)."""
        self.starts = zeros((t, e), bool, device)
        """The step's observation is its episode's first (``Observation.elapsed == 0``)."""
        self.final_index: list[tuple[int, int]] = []  # (t, e) of each truncated episode
        self.final_obs: list[Observation] = []  # single-env observations [1, ...]
        self.last_obs: Observation | None = None
        self.ptr = 0

    def add(
        self,
        obs: Observation,
        actions: np.ndarray,
        logp: np.ndarray,
        rewards: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        final_obs: Observation | None,
        memory: np.ndarray | None = None,
    ) -> None:
        t = self.ptr
        self.own[t] = obs.policy_input()
        if obs.elapsed is not None:
            self.starts[t] = obs.elapsed == 0
        if self.memory is not None:
            self.memory[t] = memory
        self.positions[t] = obs.positions
        if self.grid is not None:
            self.grid[t] = obs.grid
        self.actions[t] = actions
        self.logp[t] = logp
        self.rewards[t] = rewards
        self.terminated[t] = terminated
        self.truncated[t] = truncated
        if final_obs is not None:
            for e in np.flatnonzero(to_host(truncated)):
                self.final_index.append((t, int(e)))
                self.final_obs.append(
                    Observation(
                        copy(final_obs.lidar[e : e + 1]),
                        copy(final_obs.positions[e : e + 1]),
                        None if final_obs.grid is None or self.grid is None else copy(final_obs.grid[e : e + 1]),
                        None if final_obs.features is None else copy(final_obs.features[e : e + 1]),
                        None if final_obs.elapsed is None else copy(final_obs.elapsed[e : e + 1]),
                    )
                )
        self.ptr += 1

    @property
    def dones(self) -> np.ndarray:
        return self.terminated | self.truncated


def rewards_to_go(
    rewards: np.ndarray, dones: np.ndarray, bootstrap: np.ndarray, last_value: np.ndarray, gamma: float
) -> np.ndarray:
    """R_t = r_t + gamma * ((1 - d_t) R_{t+1} + d_t b_t), R_T = last_value.

    rewards [T, ...]; dones [T, ...] (the episode ended after step t); bootstrap [T, ...] the value
    of the state a truncated episode was cut at (0 where it terminated or is not bootstrapped);
    last_value [...] V of the observation after the last step (episodes still running). NumPy arrays or any
    array API library's.
    """
    xp = namespace(rewards)
    returns = xp.zeros_like(rewards, dtype=xp.float64)
    running = xp.astype(last_value, xp.float64)
    for t in reversed(range(rewards.shape[0])):
        d = xp.astype(dones[t], xp.float64)
        running = rewards[t] + gamma * ((1.0 - d) * running + d * bootstrap[t])
        returns[t] = running
    return xp.astype(returns, xp.float32)


def gae(
    rewards: np.ndarray,
    values: np.ndarray,
    dones: np.ndarray,
    bootstrap: np.ndarray,
    last_value: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimation; returns (advantages, returns = advantages + values).

    delta_t = r_t + gamma * ((1 - d_t) V_{t+1} + d_t b_t) - V_t, A_t = delta_t + gamma lam (1 - d_t) A_{t+1}.
    Same argument conventions as ``rewards_to_go``; values [T, ...] are V(o_t).
    """
    xp = namespace(rewards)
    adv = xp.zeros_like(rewards, dtype=xp.float64)
    running = xp.zeros_like(last_value, dtype=xp.float64)
    next_value = xp.astype(last_value, xp.float64)
    for t in reversed(range(rewards.shape[0])):
        d = xp.astype(dones[t], xp.float64)
        delta = rewards[t] + gamma * ((1.0 - d) * next_value + d * bootstrap[t]) - values[t]
        running = delta + gamma * lam * (1.0 - d) * running
        adv[t] = running
        next_value = values[t]
    return xp.astype(adv, xp.float32), xp.astype(adv + values, xp.float32)
