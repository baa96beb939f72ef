"""The PPO learner end to end on small problems: thesis preset iterations, truncation bootstrap,
checkpoints and the deployable policy."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import torch

from mjswarm.config import load_config
from mjswarm.envs import make_env
from mjswarm.learn.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from mjswarm.learn.evaluate import evaluate
from mjswarm.learn.policy import load_policy
from mjswarm.learn.ppo import PPO
from mjswarm.learn.trainer import config_yaml
from mjswarm.policies import RandomPolicy

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "configs" / "thesis"


def run_iteration(cfg):
    torch.set_num_threads(2)
    env = make_env(cfg.env)
    learner = PPO(cfg.algo, cfg.env, "cpu", seed=0)
    before = [p.detach().clone() for p in learner.critic.parameters()]
    buf, _, episodes = learner.collect(env, env.reset(0), cfg.algo.rollout_steps(cfg.env))
    stats = learner.update(buf)
    after = list(learner.critic.parameters())
    assert any(not torch.equal(a, b) for a, b in zip(before, after, strict=True))
    return buf, episodes, stats


def test_thesis_ippo_preset_runs_a_full_iteration():
    cfg = load_config(THESIS / "ippo_mixed_fixed.yaml")
    buf, episodes, stats = run_iteration(cfg)
    assert buf.rewards.size == 4900  # 7 whole episodes x 100 steps x 7 rovers
    assert len(episodes) == 7 and all(e["length"] == 100 for e in episodes)
    assert buf.grid is None and not buf.final_obs  # no grid stored for IPPO, no bootstrap in the thesis
    assert all(np.isfinite(v) for v in stats.values())


def test_thesis_mappo_preset_runs_an_iteration():
    """Table A.2 CNN per agent-sample on the full 4 x 100 x 100 tensor; a short episode keeps it to seconds."""
    over = ["env.num_envs=1", "env.num_agents=3", "env.max_steps=30", "algo.batch_size=90"]
    cfg = load_config(THESIS / "mappo_mixed_fixed.yaml", over)
    t0 = time.perf_counter()
    buf, episodes, stats = run_iteration(cfg)
    assert buf.grid.dtype == np.uint8 and buf.grid.shape == (30, 1, 3, 100, 100)  # once per env step
    assert len(episodes) == 1 and np.isfinite(stats["critic_loss"])
    assert time.perf_counter() - t0 < 120


def small(overrides: list[str] = ()):
    base = ["env.num_envs=2", "env.num_agents=3", "env.max_steps=5", "env.layout.num_targets=20",
            "algo.batch_size=42", "algo.advantage=rtg", "algo.normalize_advantage=false", "algo.value_norm=false"]
    return load_config(ROOT / "configs" / "default.yaml", [*base, *overrides])


def test_truncation_bootstraps_from_final_obs():
    cfg = small()
    env = make_env(cfg.env)
    learner = PPO(cfg.algo, cfg.env, "cpu", seed=0)
    steps = cfg.algo.rollout_steps(cfg.env)  # 42 / 6 = 7 steps: truncation after step 5
    buf, _, _ = learner.collect(env, env.reset(1), steps)
    assert buf.final_index == [(4, 0), (4, 1)]
    # the final obs is pre-reset: rovers are where step 5 left them, not back on the start ring
    assert not np.allclose(buf.final_obs[0].positions, buf.positions[5, 0])
    adv, returns, values = learner.advantages(buf)
    fo = buf.final_obs
    v_final = learner.values(np.concatenate([o.policy_input() for o in fo]), np.concatenate([o.positions for o in fo]),
                             np.concatenate([o.grid for o in fo]))
    np.testing.assert_allclose(returns[4], buf.rewards[4] + cfg.algo.gamma * v_final, rtol=1e-5)
    np.testing.assert_allclose(adv, returns - values, rtol=1e-5, atol=1e-6)
    # switched off (the thesis): truncation is terminal
    off = small(["algo.bootstrap_truncation=false"])
    learner2 = PPO(off.algo, off.env, "cpu", seed=0)
    env2 = make_env(off.env)
    buf2, _, _ = learner2.collect(env2, env2.reset(1), steps)
    _, returns2, _ = learner2.advantages(buf2)
    np.testing.assert_allclose(returns2[4], buf2.rewards[4], rtol=1e-6)


def test_minibatched_update_with_every_switch_on():
    cfg = load_config(ROOT / "configs" / "default.yaml",
                      ["env.num_envs=2", "env.num_agents=3", "env.max_steps=20", "algo.batch_size=240",
                       "algo.minibatches=4", "algo.epochs=2", "algo.chunk_size=60", "algo.entropy_coef=0.01",
                       "algo.shared_critic_pool=5", "algo.shared_critic_stem=2", "env.features.position=true",
                       "env.features.coverage=true"])
    _, _, stats = run_iteration(cfg)
    assert all(np.isfinite(v) for v in stats.values())
    assert 0.0 <= stats["clip_frac"] <= 1.0


def test_checkpoint_round_trip_and_policy(tmp_path: Path):
    cfg = small()
    learner = PPO(cfg.algo, cfg.env, "cpu", seed=3)
    path = tmp_path / "c.pt"
    save_checkpoint(path, config_yaml(cfg), learner.state_dict(), {"iteration": 4})
    raw = torch.load(path, weights_only=True)  # plain tensors and dicts only
    assert isinstance(raw["config"], str) and raw["counters"]["iteration"] == 4
    other = PPO(cfg.algo, cfg.env, "cpu", seed=99)
    other.load_state_dict(load_checkpoint(path)["learner"])
    for a, b in zip(learner.actor.parameters(), other.actor.parameters(), strict=True):
        assert torch.equal(a, b)
    policy = load_policy(path)
    obs = make_env(small(["env.num_agents=5"]).env).reset(0)  # trained with 3, runs with 5
    act = policy.act(obs, deterministic=True)
    assert act.shape == (2, 5, 2)
    np.testing.assert_array_equal(act, policy.act(obs, deterministic=True))


def test_corrupt_and_mismatched_checkpoints(tmp_path: Path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(bad)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(CheckpointError, match="not an mjswarm checkpoint"):
        load_checkpoint(foreign)
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "missing.pt")
    cfg = small()
    learner = PPO(cfg.algo, cfg.env, "cpu")
    wrong = small(["algo.actor_hidden=[32]"])
    mismatched = tmp_path / "mismatch.pt"
    save_checkpoint(mismatched, config_yaml(wrong), learner.state_dict(), {"iteration": 0})
    with pytest.raises(CheckpointError, match="do not match"):
        load_policy(mismatched)


def test_evaluate_records_and_trajectories():
    cfg = small(["env.max_steps=12"])
    res = evaluate(RandomPolicy(seed=0), cfg.env, episodes=3, seed=5, batch=2)
    assert [r["episode"] for r in res.records] == [0, 1, 2]
    assert all(r["length"] == 12 for r in res.records)
    assert res.trajectories[0].positions.shape == (13, 3, 2)
    assert int(res.trajectories[1].collected.sum()) == res.records[1]["targets_explored"]
    again = evaluate(RandomPolicy(seed=0), cfg.env, episodes=3, seed=5, batch=2)
    assert again.records == res.records
    s = res.summary()["targets_explored"]
    assert s["mean"] == pytest.approx(np.mean([r["targets_explored"] for r in res.records]))


def test_the_exploration_variance_anneals_over_the_budget(tmp_path):
    """algo.action_var_final: each iteration's rollout and update draw with the variance its progress gives,
    from action_var at the start to the final value at the end; a learned log-std cannot take it."""
    import csv

    from helpers import TINY_RUN

    from mjswarm.config import ConfigError
    from mjswarm.learn import trainer

    sets = [*TINY_RUN, "train.total_samples=480", "train.final_eval_episodes=0", "train.progress=false",
            "train.tensorboard=false", "algo.learn_log_std=false", "algo.action_var=0.5",
            "algo.action_var_final=0.1"]
    trainer.train(load_config("configs/ippo.yaml", sets), tmp_path / "run")
    with open(tmp_path / "run" / "metrics.csv") as f:
        std = [float(r["action_std"]) for r in csv.DictReader(f)]
    np.testing.assert_allclose(std, np.sqrt([0.5, 0.4, 0.3, 0.2]), rtol=1e-6)  # 4 iterations of 120 samples
    with pytest.raises(ConfigError, match="algo.action_var_final: anneals the fixed exploration variance"):
        load_config("configs/ippo.yaml", [*sets, "algo.learn_log_std=true"])
    with pytest.raises(ConfigError, match="algo.action_var_final: must be > 0"):
        load_config("configs/ippo.yaml", [*sets, "algo.action_var_final=0"])
