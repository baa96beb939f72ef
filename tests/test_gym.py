"""The Gymnasium adapter passes the official checker and mirrors the batched env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mjswarm  # noqa: F401  (registers the env id)
from mjswarm.config import ConfigError
from mjswarm.gym_env import ENV_ID, ExplorationEnv, task_env_id
from mjswarm.tasks import get_task, task_names


def test_registered_env_passes_the_checker():
    env = gym.make(ENV_ID, num_agents=3, max_steps=20)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (3, 108)
    assert env.action_space.shape == (3, 2)


def test_episode_runs_to_truncation_with_team_reward():
    env = ExplorationEnv(num_agents=7, max_steps=5)
    obs, info = env.reset(seed=0)
    assert obs.shape == (7, 108) and obs.dtype == np.float32 and info["grid"].shape == (3, 100, 100)
    total = 0.0
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert reward == pytest.approx(float(info["rewards"].sum()))
        total += reward
    assert truncated and not terminated
    assert info["episode"]["return"] == pytest.approx(total, abs=1e-4)


def test_unknown_field_is_rejected():
    with pytest.raises(ConfigError, match="num_agents"):
        ExplorationEnv(num_agnets=3)


@pytest.mark.parametrize("task", task_names())
def test_every_task_has_an_id_that_passes_the_checker(task):
    """``gym.make("mjswarm/<task>-v0")``: the task's environment (its rovers, backend, scenario), checked."""
    env = gym.make(task_env_id(task), max_steps=3)
    try:
        check_env(env.unwrapped, skip_render_check=True)
        assert env.unwrapped.cfg.backend == get_task(task).env_config().backend
        assert env.observation_space.shape[0] == get_task(task).env_config().num_agents
    finally:
        env.close()
