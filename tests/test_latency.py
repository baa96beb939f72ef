"""The action-latency wrapper delays guidance by k steps on any backend."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_layout, small_env_config

from mjswarm.envs import make_env
from mjswarm.envs.latency import ActionLatency


def moving_env(autoreset: bool = False, max_steps: int = 50):
    env = make_env(small_env_config(num_agents=1, max_steps=max_steps), autoreset=autoreset)
    env.reset(0)
    env.set_layout(0, make_layout([[50.0, 50.0]], targets=[[10.0, 90.0]]))
    return env


@pytest.mark.parametrize("k", [0, 1, 3])
def test_positions_follow_actions_k_steps_late(k: int) -> None:
    env = ActionLatency(moving_env(), k)
    env.queue[:] = 0.0
    xs = []
    for t in range(6):
        act = np.full((1, 1, 2), 0.0)
        act[0, 0, 0] = t + 1.0 if t < 2 else 0.0  # move +1 then +2 along x, then stop
        env.step(act)
        xs.append(float(env.positions[0, 0, 0]))
    moves = np.diff([50.0, *xs])
    expected = np.zeros(6)
    expected[k], expected[k + 1] = 1.0, 2.0
    np.testing.assert_allclose(moves, expected, atol=1e-9)


def test_queue_restarts_with_each_episode() -> None:
    env = ActionLatency(moving_env(autoreset=True, max_steps=2), 2)
    env.queue[:] = 0.0
    push = np.full((1, 1, 2), [1.0, 0.0])
    env.step(push)
    res = env.step(push)  # the episode ends here; the pending pushes belong to it
    assert res.done[0]
    start = env.positions.copy()
    env.step(np.zeros((1, 1, 2)))
    np.testing.assert_allclose(env.positions, start)  # nothing left over from the last episode


def test_negative_latency_is_refused() -> None:
    with pytest.raises(ValueError, match=">= 0"):
        ActionLatency(moving_env(), -1)


def test_env_config_field_wraps_every_backend_built_by_make_env():
    from mjswarm.config import load_config
    from mjswarm.envs import make_env
    from tests.helpers import make_layout

    cfg = load_config(None, ["env.num_envs=1", "env.num_agents=1", "env.action_latency=2"])
    env = make_env(cfg.env, autoreset=False)
    env.set_layout(0, make_layout([[50, 50]], [[5, 95]]))
    first = env.step(np.array([[[1.0, 0.0]]]))
    second = env.step(np.array([[[1.0, 0.0]]]))
    third = env.step(np.array([[[0.0, 0.0]]]))
    assert first.obs.positions[0, 0, 0] == 50.0 and second.obs.positions[0, 0, 0] == 50.0
    assert third.obs.positions[0, 0, 0] == 51.0  # the first action lands two steps late
