"""The native batched TorchRL environment and the PettingZoo view under TorchRL's wrapper."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.libs.pettingzoo import PettingZooWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from mjswarm import pettingzoo  # noqa: E402
from mjswarm.envs import make_env  # noqa: E402
from mjswarm.envs.config import EnvConfig  # noqa: E402
from mjswarm.tasks import get_task, task_names  # noqa: E402
from mjswarm.torchrl import GROUP, make_torchrl_env  # noqa: E402


@pytest.mark.parametrize("task", task_names())
def test_every_task_passes_check_env_specs(task):
    env = make_torchrl_env(task=task, num_envs=8, max_steps=4)
    try:
        check_env_specs(env)
        cfg = get_task(task).env_config()
        obs = env.reset()[GROUP, "observation"]
        assert obs.shape[:2] == (8, cfg.num_agents) and env.cfg.backend == cfg.backend
    finally:
        env.close()


def test_a_seeded_rollout_is_the_raw_envs():
    """set_seed(s) + rollout: the observations and rewards of SwarmEnv.reset(s) stepped with the same actions."""
    env = make_torchrl_env(num_envs=3, num_agents=4, max_steps=50)
    env.set_seed(11)
    generator = torch.Generator().manual_seed(0)
    actions = [torch.rand(3, 4, 2, generator=generator) * 4 - 2 for _ in range(6)]
    it = iter(actions)

    def policy(td):
        td[GROUP, "action"] = next(it)
        return td

    out = env.rollout(6, policy)
    raw = make_env(EnvConfig(num_envs=3, num_agents=4, max_steps=50), autoreset=False)
    obs = raw.reset(11)
    np.testing.assert_array_equal(out[GROUP, "observation"][:, 0].numpy(), obs.policy_input())
    for t, a in enumerate(actions):
        result = raw.step(a.numpy().astype(np.float64))
        np.testing.assert_array_equal(out["next", GROUP, "observation"][:, t].numpy(), result.obs.policy_input())
        np.testing.assert_array_equal(out["next", GROUP, "reward"][:, t, :, 0].numpy(), result.rewards)
    raw.close()
    env.close()


def test_reset_mask_starts_only_the_masked_swarms():
    env = make_torchrl_env(num_envs=3, num_agents=2, max_steps=3)
    td = env.reset()
    for _ in range(3):
        td[GROUP, "action"] = torch.zeros(3, 2, 2)
        td = env.step(td)["next"]
    assert td["done"].all() and td[GROUP, "done"].all()
    before = env.swarm.positions.copy()
    td = env.reset(td.set("_reset", torch.tensor([[True], [False], [False]])))
    assert td["done"].squeeze(-1).tolist() == [False, True, True]
    assert env.swarm.step_count.tolist() == [0, 3, 3]
    np.testing.assert_array_equal(env.swarm.positions[1:], before[1:])
    env.close()


def test_collector_style_auto_reset_runs_through_episode_ends():
    env = make_torchrl_env(num_envs=2, num_agents=2, max_steps=4)
    out = env.rollout(10, break_when_any_done=False)
    done = out["next", "done"].squeeze(-1)
    assert done[:, [3, 7]].all() and done.sum() == 4  # each swarm ends at steps 4 and 8 and starts again
    assert (out["next", GROUP, "done"].squeeze(-1) == done[..., None]).all()
    env.close()


def test_pettingzoo_view_passes_check_env_specs_under_the_wrapper():
    env = PettingZooWrapper(pettingzoo.parallel_env(task="thesis_rich", max_steps=5), use_mask=False)
    check_env_specs(env)
    assert env.group_map == {"rover": [f"rover_{i}" for i in range(7)]}


def test_workers_are_refused():
    with pytest.raises(ValueError, match="env.workers must be 1"):
        from mjswarm.torchrl import SwarmTorchRLEnv

        SwarmTorchRLEnv(EnvConfig(num_envs=2, workers=2))
