"""The PettingZoo view: one ParallelEnv agent per rover over a real batched SwarmEnv."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from mjswarm.envs import make_env
from mjswarm.pettingzoo import parallel_env

SMALL = {"num_agents": 3, "max_steps": 15, "layout": {"num_targets": 30}}


def test_parallel_api_test_passes():
    parallel_api_test(parallel_env(**SMALL), num_cycles=40)


def test_parallel_seed_test_passes():
    parallel_seed_test(lambda: parallel_env(**SMALL), num_cycles=30)


def test_agents_spaces_and_observations_are_the_rovers_policy_inputs():
    env = parallel_env(**SMALL, features={"position": True, "time": True})
    assert env.possible_agents == ["rover_0", "rover_1", "rover_2"]
    space = env.action_space("rover_1")
    assert space.shape == (2,) and space.high[0] == env.cfg.max_action and space.low[0] == -env.cfg.max_action
    obs, infos = env.reset(seed=4)
    swarm = make_env(env.cfg, autoreset=False)  # the batched env itself, same seed
    expected = swarm.reset(4).policy_input()[0]
    assert env.observation_space("rover_0").shape == (expected.shape[1],)
    for i, agent in enumerate(env.possible_agents):
        np.testing.assert_array_equal(obs[agent], expected[i])
        assert env.observation_space(agent).contains(obs[agent])
        np.testing.assert_allclose(infos[agent]["position"], swarm.positions[0, i])
    moves = {"rover_0": np.array([1.0, 0.5], np.float32), "rover_2": np.array([-2.0, 0.0], np.float32)}
    obs, rewards, _, _, infos = env.step(moves)
    joint = np.array([[[1.0, 0.5], [0.0, 0.0], [-2.0, 0.0]]])  # a missing rover stays put
    result = swarm.step(joint)
    for i, agent in enumerate(env.possible_agents):
        np.testing.assert_array_equal(obs[agent], result.obs.policy_input()[0, i])
        assert rewards[agent] == pytest.approx(float(result.rewards[0, i]))


def test_episode_ends_for_every_rover_at_the_step_limit():
    env = parallel_env(**SMALL)
    env.reset(seed=1)
    for _ in range(SMALL["max_steps"]):
        assert env.agents
        _, _, terms, truncs, _ = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert env.agents == [] and all(truncs.values()) and not any(terms.values())
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_parallel_api_test_passes_on_mujoco():
    parallel_api_test(parallel_env(**SMALL, backend="mujoco", occupancy="raster"), num_cycles=8)


@pytest.mark.parametrize("task", ["thesis_rich", "coverage"])
def test_named_tasks_pass_the_api_and_seed_tests(task):
    """parallel_env(task=NAME, **overrides): the task's environment, overrides on top (issue #12 item 6)."""
    env = parallel_env(task=task, max_steps=8)
    assert env.cfg.max_steps == 8 and env.cfg.layout.mode == "rich" and env.cfg.num_agents == 7
    assert env.cfg.scenario == ("coverage" if task == "coverage" else "exploration")
    parallel_api_test(env, num_cycles=10)
    parallel_seed_test(lambda: parallel_env(task=task, max_steps=8))


def test_unknown_task_names_the_tasks():
    with pytest.raises(Exception, match="thesis_rich"):
        parallel_env(task="thesis_rcih")
