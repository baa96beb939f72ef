"""Rollout storage and the return / advantage estimators.

One slot per env step: per-rover policy inputs (LIDAR and features), positions, actions, log-probs and rewards, and the
shared occupancy grid stored *once per env step* as uint8 (never a float 4 x H x W per
agent-sample). Observations of truncated episodes (``info['final_obs']``) are kept for the
bootstrap ``V(final_obs)``.
"""

from __future__ import annotations

import numpy as np

from mjswarm.envs.core import Observation


class RolloutBuffer:
    """T env steps x E environments x N rovers."""

    def __init__(
        self, steps: int, num_envs: int, num_agents: int, own_dim: int, grid_shape: tuple[int, ...] | None,
        memory_size: int = 0,
    ) -> None:
        t, e, n = steps, num_envs, num_agents
        self.steps, self.num_envs, self.num_agents = t, e, n
        self.own = np.zeros((t, e, n, own_dim), dtype=np.float32)
        """What each rover's actor saw (``Observation.policy_input``)."""
        self.positions = np.zeros((t, e, n, 2), dtype=np.float32)
        self.grid = None if grid_shape is None else np.zeros((t, e, *grid_shape), dtype=np.uint8)
        self.actions = np.zeros((t, e, n, 2), dtype=np.float32)
        self.logp = np.zeros((t, e, n), dtype=np.float32)
        self.rewards = np.zeros((t, e, n), dtype=np.float32)
        self.terminated = np.zeros((t, e), dtype=bool)
        self.truncated = np.zeros((t, e), dtype=bool)
        self.memory = np.zeros((t, e, n, memory_size), dtype=np.float32) if memory_size else None
        """A recurrent actor's memory at the start of each step (after the reset where an episode starts)."""
        self.starts = np.zeros((t, e), dtype=bool)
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
            for e in np.flatnonzero(truncated):
                self.final_index.append((t, int(e)))
                self.final_obs.append(
                    Observation(
                        final_obs.lidar[e : e + 1].copy(),
                        final_obs.positions[e : e + 1].copy(),
                        None if final_obs.grid is None or self.grid is None else final_obs.grid[e : e + 1].copy(),
                        None if final_obs.features is None else final_obs.features[e : e + 1].copy(),
                        None if final_obs.elapsed is None else final_obs.elapsed[e : e + 1].copy(),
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
    last_value [...] V of the observation after the last step (episodes still running).
    """
    returns = np.zeros_like(rewards, dtype=np.float64)
    running = last_value.astype(np.float64)
    for t in reversed(range(len(rewards))):
        d = dones[t].astype(np.float64)
        running = rewards[t] + gamma * ((1.0 - d) * running + d * bootstrap[t])
        returns[t] = running
    return returns.astype(np.float32)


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
    adv = np.zeros_like(rewards, dtype=np.float64)
    running = np.zeros_like(last_value, dtype=np.float64)
    next_value = last_value.astype(np.float64)
    for t in reversed(range(len(rewards))):
        d = dones[t].astype(np.float64)
        delta = rewards[t] + gamma * ((1.0 - d) * next_value + d * bootstrap[t]) - values[t]
        running = delta + gamma * lam * (1.0 - d) * running
        adv[t] = running
        next_value = values[t]
    return adv.astype(np.float32), (adv + values).astype(np.float32)
