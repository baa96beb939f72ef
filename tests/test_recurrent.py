"""The GRU actor (algo.actor_memory=gru): unrolling equals stepping, the update's truncated BPTT recomputes
exactly the log-probabilities the rollout drew its actions with (memory restored at each sequence start and
zeroed where an episode starts inside it), and a deployed policy starts each episode afresh."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from helpers import TINY_RUN

from mjswarm.config import ConfigError, load_config
from mjswarm.envs import make_env
from mjswarm.learn.networks import RecurrentActor
from mjswarm.learn.policy import Policy
from mjswarm.learn.ppo import PPO

RECURRENT = [*TINY_RUN, "algo.actor_memory=gru", "algo.actor_memory_size=8", "env.occupancy_grid=false"]


def test_unrolling_a_sequence_equals_stepping_it_with_resets() -> None:
    cfg = load_config("configs/ippo.yaml", RECURRENT)
    actor = RecurrentActor(cfg.env.policy_dim, cfg.algo)
    gen = torch.Generator().manual_seed(0)
    own = torch.randn(6, 3, 2, cfg.env.policy_dim, generator=gen)
    h0 = torch.randn(3, 2, 8, generator=gen)
    starts = torch.tensor([[1, 0, 0], [0, 1, 0], [0, 0, 0], [1, 0, 1], [0, 0, 0], [0, 1, 0]], dtype=torch.bool)
    unrolled = actor.unroll(own, h0, starts).mean
    h, means = h0, []
    for t in range(6):
        if t > 0:  # the first step's state is the one given (the rollout stored it after its reset)
            h = h * (~starts[t]).float()[:, None, None]
        dist, h = actor.step(own[t], h)
        means.append(dist.mean)
    torch.testing.assert_close(unrolled, torch.stack(means))
    assert not torch.allclose(unrolled[1, 1], actor.unroll(own, h0, torch.zeros_like(starts)).mean[1, 1])


@pytest.mark.parametrize("bptt", [1, 7, 100])
def test_the_update_recomputes_the_rollout_log_probs(bptt: int) -> None:
    # 20-step episodes over 45-step rollouts of 2 envs: episodes start inside sequences and sequences of two
    # lengths (7 and 3) meet in one minibatch
    cfg = load_config("configs/ippo.yaml", [*RECURRENT, f"algo.bptt_steps={bptt}", "algo.batch_size=270",
                                            "algo.minibatches=3"])
    env = make_env(cfg.env)
    learner = PPO(cfg.algo, cfg.env, "cpu", seed=1)
    _, obs, _ = learner.collect(env, env.reset(3), 45)  # a first rollout: the next starts from carried memory
    buf, _, episodes = learner.collect(env, obs, 45)
    assert episodes and buf.starts.any() and buf.memory[0].any()
    t, e, n = buf.rewards.shape
    flat = lambda x: torch.as_tensor(x.reshape(t * e, *x.shape[2:]))  # noqa: E731
    own, actions, memory, starts, old = (flat(buf.own), flat(buf.actions), flat(buf.memory), flat(buf.starts),
                                         flat(buf.logp))
    seen = []
    for chunks in learner._minibatches(t, e, n):
        for idx, length in chunks:
            assert length is not None and len(idx) % length == 0
            with torch.no_grad():
                _, logp = learner._unroll(own[idx], actions[idx], memory, starts[idx], idx, length)
            torch.testing.assert_close(logp, old[idx], rtol=1e-4, atol=1e-4)
            seen += idx.tolist()
    assert sorted(seen) == list(range(t * e))  # every step exactly once per epoch
    stats = learner.update(buf)
    assert np.isfinite(list(stats.values())).all() and stats["approx_kl"] < 0.1


def test_a_deployed_recurrent_policy_starts_every_episode_afresh() -> None:
    cfg = load_config("configs/ippo.yaml", RECURRENT)
    env = make_env(cfg.env)
    policy = Policy(PPO(cfg.algo, cfg.env, "cpu", seed=0).actor, cfg)
    obs = env.reset(5)
    for _ in range(cfg.env.max_steps):  # to the end of the episodes: auto-reset gives first observations
        obs = env.step(policy.act(obs)).obs
    assert (obs.elapsed == 0).all() and policy.memory.abs().sum() > 0
    # with its memory of the last episode, the policy acts at the new start as a fresh one does
    np.testing.assert_array_equal(policy.act(obs), Policy(policy.actor, cfg).act(obs))
    obs = env.step(policy.act(obs)).obs
    assert (obs.elapsed == 1).all()
    assert not np.array_equal(policy.act(obs), Policy(policy.actor, cfg).act(obs))  # inside it, memory counts
    with pytest.raises(ValueError, match="Observation.elapsed"):
        obs.elapsed = None
        policy.act(obs)


def test_memory_settings_are_validated() -> None:
    with pytest.raises(ConfigError, match=r"algo\.actor_memory: 'lstm' is not one of \['none', 'gru'\]"):
        load_config(None, ["algo.actor_memory=lstm"])
    with pytest.raises(ConfigError, match=r"algo\.bptt_steps: must be >= 1"):
        load_config(None, ["algo.bptt_steps=0"])
