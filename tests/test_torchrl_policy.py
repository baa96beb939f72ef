"""Deployed policies in the field's views: TorchRL's rollout through PolicyModule and the PettingZoo view through
PolicyAgents act as ``Policy.act`` on the raw environment, a recurrent policy's memory carried from step to step
and restarted with each episode."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from helpers import TINY_RUN  # noqa: E402

from mjswarm.config import load_config  # noqa: E402
from mjswarm.envs import make_env  # noqa: E402
from mjswarm.envs.config import EnvConfig  # noqa: E402
from mjswarm.learn.learners import learner_type  # noqa: E402
from mjswarm.learn.policy import Policy, load_policy  # noqa: E402
from mjswarm.pettingzoo import ExplorationParallelEnv, PolicyAgents  # noqa: E402
from mjswarm.torchrl import GROUP, SwarmTorchRLEnv, make_torchrl_env  # noqa: E402
from mjswarm.torchrl_policy import MEMORY, PolicyModule  # noqa: E402

MEMORIES = {"feedforward": [], "gru": ["algo.actor_memory=gru", "algo.actor_memory_size=8"]}


def _policy(memory: str) -> Policy:
    """A fresh (randomly initialised) policy of the tiny world, its episodes 4 steps long."""
    cfg = load_config("configs/ippo.yaml", [*TINY_RUN, *MEMORIES[memory], "env.max_steps=4",
                                            "env.occupancy_grid=false"])
    torch.manual_seed(0)
    return Policy(learner_type(cfg.algo.name).build_actor(cfg.algo, cfg.env), cfg)


def _raw_actions(policy: Policy, cfg: EnvConfig, seed: int, steps: int) -> list[np.ndarray]:
    """``Policy.act`` stepping the raw environment, each finished swarm started again from its own stream (what
    TorchRL's rollout asks of the environment through ``"_reset"``)."""
    policy = Policy(policy.actor, policy.config)  # fresh memory
    env = make_env(cfg, autoreset=False)
    obs, actions = env.reset(seed), []
    for _ in range(steps):
        actions.append(policy.act(obs))
        result = env.step(actions[-1].astype(np.float64))
        obs = env.reset_envs(np.flatnonzero(result.done)) if result.done.any() else result.obs
    env.close()
    return actions


@pytest.mark.parametrize("memory", list(MEMORIES))
def test_a_torchrl_rollout_acts_as_the_policy_on_the_raw_env(memory: str) -> None:
    policy = _policy(memory)
    module = PolicyModule(policy)
    env = module.wrap(SwarmTorchRLEnv(policy.config.env))
    env.set_seed(5)
    out = env.rollout(10, module, break_when_any_done=False)  # episodes end at steps 4 and 8
    expected = _raw_actions(policy, policy.config.env, 5, 10)
    for t, a in enumerate(expected):
        np.testing.assert_allclose(out[GROUP, "action"][:, t].numpy(), a, rtol=1e-6, atol=1e-6)
    if memory == "gru":
        starts = out["is_init"].squeeze(-1)
        assert starts[:, [0, 4, 8]].all() and starts.sum() == 6
        assert not out[MEMORY][:, [0, 4, 8]].any() and out[MEMORY][:, [1, 5, 9]].abs().gt(0).all()
        stateless = Policy(policy.actor, policy.config)  # every step starts afresh: other actions after the first
        fresh = stateless.act_on(out[GROUP, "observation"][:, 1].numpy(), np.zeros(2, dtype=np.int64))
        assert not np.allclose(fresh, expected[1], atol=1e-4)
    env.close()


def test_a_recurrent_module_outside_its_wrapper_is_refused() -> None:
    policy = _policy("gru")
    env = SwarmTorchRLEnv(policy.config.env)
    with pytest.raises(KeyError, match="PolicyModule.wrap"):
        PolicyModule(policy)(env.reset())
    env.close()


def test_a_committed_policy_loads_as_a_module() -> None:
    path = "results/baselines/policies/thesis_rich_ippo_s0.pt"
    module = PolicyModule.load(path)
    with pytest.raises(ValueError, match="inputs per rover, the policy reads"):
        module.wrap(make_torchrl_env(task="thesis_rich", num_envs=2))  # the task's own features are not its
    env = module.make_env(task="thesis_rich", num_envs=2)
    env.set_seed(3)
    out = env.rollout(3, module)
    expected = _raw_actions(load_policy(path), env.base_env.cfg, 3, 3)
    for t, a in enumerate(expected):
        np.testing.assert_allclose(out[GROUP, "action"][:, t].numpy(), a, rtol=1e-6, atol=1e-6)
    env.close()


def test_pettingzoo_agents_act_as_the_policy_on_the_raw_env() -> None:
    policy = _policy("gru")
    cfg = policy.config.env
    cfg.num_envs = 1
    env, agents = ExplorationParallelEnv(cfg), PolicyAgents(policy)
    reference = Policy(policy.actor, policy.config)
    raw = make_env(cfg, autoreset=False)
    for seed in (2, 9):  # two episodes: the memory restarts with the second
        obs, _ = env.reset(seed=seed)
        agents.reset()
        expected = raw.reset(seed)
        while env.agents:
            actions = agents.act(obs)
            want = reference.act(expected)[0]
            for i, agent in enumerate(env.possible_agents):
                np.testing.assert_allclose(actions[agent], want[i], rtol=1e-6, atol=1e-6)
            obs, *_ = env.step(actions)
            expected = raw.step(want[None].astype(np.float64)).obs
    assert agents.policy.memory is not None and agents.policy.memory.abs().gt(0).any()
    env.close()
    raw.close()
