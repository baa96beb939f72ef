"""The dm_env view passes dm_env's own conformance tests on both backends and mirrors the batched env."""

from __future__ import annotations

import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils

from mjswarm.dm_env import SwarmEnvironment, environment
from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig


class KinematicConformance(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self) -> SwarmEnvironment:
        return environment(task="thesis_rich", seed=0, max_steps=12)


class MujocoConformance(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self) -> SwarmEnvironment:
        return environment(task="thesis_rich_mujoco_slide", seed=0, max_steps=6, occupancy="raster")


def test_an_episode_is_the_batched_envs_and_ends_in_truncation():
    env = environment(num_agents=3, max_steps=4, seed=7)
    first = env.reset()
    assert first.first() and first.reward is None and first.discount is None
    assert first.observation["policy_input"].shape == (3, 108)
    assert first.observation["grid"].shape == env.observation_spec()["grid"].shape
    cfg = EnvConfig(num_agents=3, max_steps=4, num_envs=1)
    twin = make_env(cfg, autoreset=False)
    seed = int(np.random.default_rng(7).integers(2**31))
    np.testing.assert_array_equal(twin.reset(seed).policy_input()[0], first.observation["policy_input"])
    rng = np.random.default_rng(0)
    steps = []
    while not (steps and steps[-1].last()):
        action = rng.uniform(-1, 1, (3, 2))
        steps.append(env.step(action))
        result = twin.step(action[None])
        np.testing.assert_array_equal(steps[-1].reward, result.rewards[0])
    assert len(steps) == 4 and steps[-1].discount == 1.0  # truncated at max_steps, not terminated
    assert env.step(np.zeros((3, 2))).first()  # a step after the last starts the next episode
    env.close()
    twin.close()


def test_task_and_config_together_are_refused():
    with pytest.raises(ValueError, match="either a task or a config"):
        SwarmEnvironment({"num_agents": 3}, task="thesis_rich")
