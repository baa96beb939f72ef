"""env.workers: environments stepped in worker processes are bit-identical to one serial env, on both
backends, through resets, auto-resets, noise, latency, checkpoints, training and evaluation."""

from __future__ import annotations

import csv
import io
import os
import signal
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import TINY_RUN

from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.workers import THREAD_VARS, WorkerPoolEnv, shards
from mjswarm.typedconfig import ConfigError, from_dict

ROOT = Path(__file__).resolve().parents[1]


def config(**fields) -> EnvConfig:
    base = {"num_envs": 5, "num_agents": 3, "max_steps": 9, "layout": {"num_targets": 40, "num_obstacles": 4},
            "features": {"position": True, "last_action": True, "time": True, "coverage": True}}
    return from_dict(EnvConfig, {**base, **fields}, "env")


def rollout(cfg: EnvConfig, steps: int, seed: int = 11) -> list[np.ndarray]:
    """Everything a learner reads, step by step, flattened to a list of arrays."""
    env = make_env(cfg)
    rng = np.random.default_rng(0)
    try:
        obs = env.reset(seed)
        out = [obs.policy_input(), obs.positions] + ([obs.grid] if obs.grid is not None else [])
        for _ in range(steps):
            res = env.step(rng.uniform(-2, 2, (cfg.num_envs, cfg.num_agents, 2)))
            out += [res.obs.policy_input(), res.rewards, res.terminated, res.truncated,
                    *(res.info[k] for k in ("found", "collided", "agent_collisions", "obstacle_collisions"))]
            if res.obs.grid is not None:
                out.append(res.obs.grid)
            episode = res.info["episode"]
            if episode is not None:
                done = episode["done"]
                out += [done, res.info["final_obs"].policy_input()[done]]
                out += [episode[k][done] for k in sorted(episode) if k != "done"]
        out += [env.targets_alive.copy(), env.positions.copy()]
        return out
    finally:
        env.close()


def assert_same(a: list[np.ndarray], b: list[np.ndarray]) -> None:
    assert len(a) == len(b)
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        assert x.shape == y.shape and x.dtype == y.dtype, i
        assert np.array_equal(x, y), f"array {i} differs"


def test_shards_are_contiguous_and_balanced() -> None:
    assert shards(5, 2) == [(0, 3), (3, 2)]
    assert shards(16, 3) == [(0, 6), (6, 5), (11, 5)]
    assert shards(2, 4) == [(0, 1), (1, 1)]


@pytest.mark.parametrize("workers", [2, 3])
def test_kinematic_pool_is_bit_identical_to_serial(workers: int) -> None:
    # 20 steps of 9-step episodes: auto-resets in every env; noise and latency draw per environment
    serial = rollout(config(lidar_noise=0.05, action_latency=1), 20)
    assert_same(serial, rollout(config(lidar_noise=0.05, action_latency=1, workers=workers), 20))


def test_coverage_scenario_pool_is_bit_identical_to_serial() -> None:
    assert_same(rollout(config(scenario="coverage"), 12), rollout(config(scenario="coverage", workers=2), 12))


def test_mujoco_pool_is_bit_identical_to_serial() -> None:
    cfg = {"backend": "mujoco", "num_envs": 3, "occupancy": "raster", "max_steps": 6}
    assert_same(rollout(config(**cfg), 8), rollout(config(**cfg, workers=2), 8))


@pytest.mark.slow  # EGL off-screen rendering in two worker processes
def test_mujoco_pool_rendered_occupancy_is_bit_identical_to_serial() -> None:
    cfg = {"backend": "mujoco", "num_envs": 2, "occupancy": "rendered", "max_steps": 5}
    assert_same(rollout(config(**cfg), 6), rollout(config(**cfg, workers=2), 6))


def test_state_dict_round_trip_resumes_bit_for_bit() -> None:
    cfg = config(workers=2, lidar_noise=0.02)
    actions = np.random.default_rng(1).uniform(-2, 2, (12, cfg.num_envs, cfg.num_agents, 2))
    env = make_env(cfg)
    try:
        env.reset(5)
        for a in actions[:5]:
            env.step(a)
        buf = io.BytesIO()
        torch.save(env.state_dict(), buf)  # what a checkpoint holds, read back as the trainer does
        state = torch.load(io.BytesIO(buf.getvalue()), weights_only=True)
        straight = [env.step(a).obs.policy_input() for a in actions[5:]]
    finally:
        env.close()
    again = make_env(cfg)
    try:
        again.reset(999)  # a different episode, overwritten by the loaded state
        again.load_state_dict(state)
        assert_same(straight, [again.step(a).obs.policy_input() for a in actions[5:]])
    finally:
        again.close()
    other = make_env(config(workers=3))
    try:
        with pytest.raises(ValueError, match="shards"):
            other.load_state_dict(state)
    finally:
        other.close()


def test_worker_errors_reach_the_caller_and_close_frees_everything() -> None:
    env = WorkerPoolEnv(config(workers=2))
    procs = list(env._procs)
    try:
        env.reset(0)
        with pytest.raises(ValueError, match="actions must have shape"):
            env.step(np.zeros((2, 3, 2)))
        from helpers import make_layout

        with pytest.raises(RuntimeError, match="layout has 1 rovers"):
            env.set_layout(4, make_layout([[50, 50]]))  # env 4 lives in worker 1
        env.step(np.zeros((5, 3, 2)))  # the pool still works after a worker reported an error
        assert len(procs) == 1  # shard 0 is stepped by the parent itself
        os.kill(procs[0].pid, signal.SIGKILL)
        procs[0].join(5)
        with pytest.raises(RuntimeError, match="died"):
            env.step(np.zeros((5, 3, 2)))
    finally:
        env.close()
    assert not any(p.is_alive() for p in procs)
    env.close()  # idempotent


@pytest.mark.parametrize("workers, message", [(0, "must lie in"), (6, "env.num_envs=5")])
def test_bad_worker_counts_are_rejected(workers: int, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        config(workers=workers).validate()


def _train(out: Path, *sets: str) -> list[dict[str, str]]:
    from mjswarm.cli.train import main

    args = ["--config", "configs/ippo.yaml", "--out", str(out), "--set", *TINY_RUN, "train.total_samples=360",
            "train.torch_threads=1", "train.tensorboard=false", "train.progress=false", "train.final_eval_episodes=2",
            *sets]
    import sys

    old, sys.argv = sys.argv, ["mjswarm-train", *args]
    try:
        assert main() == 0
    finally:
        sys.argv = old
    with open(out / "metrics.csv", newline="") as f:
        timing = ("samples_per_s", "iter_s", "wall_s")
        return [{k: v for k, v in r.items() if k not in timing} for r in csv.DictReader(f)]


def test_training_and_evaluation_with_workers_match_serial(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    serial = _train(tmp_path / "serial")
    pooled = _train(tmp_path / "pooled", "env.workers=2")
    assert serial == pooled
    import json

    final = [json.loads((tmp_path / d / "eval.json").read_text())["episodes"] for d in ("serial", "pooled")]
    assert final[0] == final[1] and len(final[0]) == 2


@pytest.mark.slow  # starts a private Ray instance on loopback (~10-20 s)
def test_ray_actor_shards_are_bit_identical_to_serial() -> None:
    pytest.importorskip("ray")
    cfg = {"backend": "mujoco", "num_envs": 3, "occupancy": "raster", "max_steps": 6}
    serial = rollout(config(**cfg), 8)
    assert_same(serial, rollout(config(**cfg, workers=2, ray="local"), 8))
    import ray

    assert not ray.is_initialized()  # the pool started the instance, and its close shut it down


@pytest.mark.slow  # a private Ray instance on loopback, trained through the CLI
def test_training_on_ray_actors_matches_serial(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("ray")
    monkeypatch.chdir(ROOT)
    assert _train(tmp_path / "serial") == _train(tmp_path / "ray", "env.workers=2", "env.ray=local")


def test_resume_with_other_workers_names_the_shards(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """Where environments run is not the task (no 'task changed' refusal), but a pool's saved state is per
    shard: a resume with another worker count says so instead of stepping on from a wrong state."""
    import sys

    from mjswarm.cli.train import main

    monkeypatch.chdir(ROOT)
    _train(tmp_path / "run", "env.workers=2")
    old, sys.argv = sys.argv, ["mjswarm-train", "--resume", str(tmp_path / "run"),
                               "--set", "train.total_samples=480", "env.workers=1"]
    try:
        assert main() != 0
    finally:
        sys.argv = old
    err = capsys.readouterr().err
    assert "env.workers=2 worker shards" in err and "changed" not in err


def test_bench_ceiling_runs_independent_processes(monkeypatch):
    """scripts/bench_mujoco.py reads a pool's scaling against the same envs in processes that never talk:
    its helper really steps each part in a process of its own, times the whole span as often as asked, leaves
    this process's thread settings as they were, and ends its processes."""
    import importlib

    monkeypatch.syspath_prepend(str(ROOT / "scripts"))  # spawned children import the helper from there
    bench = importlib.import_module("bench_mujoco")
    before = {k: os.environ.get(k) for k in THREAD_VARS}
    with bench.IndependentShards(config(num_envs=3, workers=2), procs=2, steps=4) as shards:
        rates = [shards.steps_per_s() for _ in range(2)]
        children = shards._children
        assert all(child.is_alive() for child in children)  # waiting between timed runs
    assert all(np.isfinite(rate) and rate > 0 for rate in rates)
    assert not any(child.is_alive() for child in children)
    assert {k: os.environ.get(k) for k in THREAD_VARS} == before
