"""Gymnasium view of one swarm: observations (N, 3B + F) (LIDAR, then ``env.features``), actions (N, 2), team reward.

The batched ``SwarmEnv`` is the source of truth; this adapter runs one environment of it
without auto-reset so that Gymnasium tools (``check_env``, wrappers) work unchanged.
Per-rover rewards, the positions and, when computed, the occupancy grid are in ``info``.

    import gymnasium as gym, mjswarm                       # importing mjswarm registers the ids
    env = gym.make("mjswarm/thesis_rich-v0")               # a named task's environment (mjswarm-tasks)
    env = gym.make("mjswarm/Exploration-v0", num_agents=3)  # EnvConfig fields over the defaults
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import SwarmEnv
from mjswarm.typedconfig import from_dict, validate_tree

ENV_ID = "mjswarm/Exploration-v0"


def task_env_id(task: str) -> str:
    """The Gymnasium id of a named task: ``mjswarm/<task>-v0``."""
    return f"mjswarm/{task}-v0"


def one_swarm(config: EnvConfig | dict[str, Any] | None, fields: dict[str, Any],
              task: str | None = None) -> tuple[EnvConfig, SwarmEnv]:
    """A validated one-environment config (an EnvConfig, or a mapping and field overrides; or a named task's
    environment with field overrides over it) and its swarm without auto-reset: what the single-swarm views
    (Gymnasium, PettingZoo, dm_env) run on."""
    if task is not None:
        if config is not None:
            raise ValueError("pass either a task or a config, not both")
        from mjswarm.tasks import get_task
        from mjswarm.typedconfig import merge, to_dict

        config, fields = merge(to_dict(get_task(task).env_config()), fields), {}
    if config is None or isinstance(config, dict):
        config = from_dict(EnvConfig, {**(config or {}), **fields}, "env")
    elif fields:
        raise ValueError("pass either an EnvConfig or field overrides, not both")
    config.num_envs = 1
    validate_tree(config)
    return config, make_env(config, autoreset=False)


def policy_input_box(config: EnvConfig, rovers: int | None = None) -> gym.spaces.Box:
    """The space of one rover's policy input (``rovers=None``) or of ``rovers`` stacked ones: LIDAR in [0, 1],
    features in [-1, 1]."""
    low = np.concatenate([np.zeros(config.obs_dim), -np.ones(config.features.dim)]).astype(np.float32)
    if rovers is not None:
        low = np.tile(low, (rovers, 1))
    return gym.spaces.Box(low, np.ones_like(low), dtype=np.float32)


class ExplorationEnv(gym.Env):
    """One swarm-exploration episode at a time. Reward: the sum of the rovers' rewards."""

    metadata = {"render_modes": []}

    def __init__(self, config: EnvConfig | dict[str, Any] | None = None, task: str | None = None,
                 **fields: Any) -> None:
        config, self.swarm = one_swarm(config, fields, task)
        self.cfg = config
        n = config.num_agents
        self.observation_space = policy_input_box(config, n)
        self.action_space = gym.spaces.Box(-config.max_action, config.max_action, shape=(n, 2), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(2**31))
        obs = self.swarm.reset(seed)
        return obs.policy_input()[0].copy(), self._info(obs)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        result = self.swarm.step(np.asarray(action, dtype=np.float64)[None])
        info = self._info(result.obs)
        info["rewards"] = result.rewards[0].copy()
        info["found"] = result.info["found"][0].copy()
        info["collided"] = result.info["collided"][0].copy()
        if result.info["episode"] is not None:
            info["episode"] = {k: float(v[0]) for k, v in result.info["episode"].items()}
        return (result.obs.policy_input()[0].copy(), float(result.rewards[0].sum()),
                bool(result.terminated[0]), bool(result.truncated[0]), info)

    @staticmethod
    def _info(obs: Any) -> dict:
        info = {"positions": obs.positions[0].copy()}
        if obs.grid is not None:
            info["grid"] = obs.grid[0].copy()
        return info

    def close(self) -> None:
        self.swarm.close()


def register() -> None:
    """Register ``mjswarm/Exploration-v0`` and ``mjswarm/<task>-v0`` for every named task with Gymnasium
    (idempotent). Episodes end in the environment itself (``max_steps``), so no TimeLimit is added."""
    from mjswarm.tasks import task_names

    entry = "mjswarm.gym_env:ExplorationEnv"
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point=entry)
    for task in task_names():
        if task_env_id(task) not in gym.registry:
            gym.register(id=task_env_id(task), entry_point=entry, kwargs={"task": task})
