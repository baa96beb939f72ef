"""env.faults (issue #20, item 5): rover failures, pose-estimate noise and LIDAR beam dropout on both backends,
drawn per environment (worker shards draw what serial draws), nothing drawn when off."""

from __future__ import annotations

import numpy as np
import pytest
from test_env_workers import assert_same, config, rollout

from mjswarm.envs import make_env
from mjswarm.typedconfig import ConfigError, from_dict

BACKENDS = [{"backend": "kinematic"}, {"backend": "mujoco", "occupancy": "raster"}]


def steps(env, k: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    results = []
    for _ in range(k):
        results.append(env.step(rng.uniform(-2, 2, (env.num_envs, env.num_agents, 2))))
    return results


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: b["backend"])
def test_failed_rovers_stop_and_go_dark_while_the_others_carry_on(backend):
    env = make_env(config(**backend, num_envs=2, max_steps=50, faults={"rover_failure_rate": 0.08}))
    rng = np.random.default_rng(0)
    try:
        env.reset(5)
        for _ in range(8):
            failed = env.faults.failed.copy()
            before = env.positions.copy()
            res = env.step(rng.uniform(-2, 2, (2, 3, 2)))
            moved = np.linalg.norm(env.positions - before, axis=-1)
            assert (moved[failed] < 0.05).all(), moved[failed]  # a failed rover stays where it is
            assert (res.obs.lidar[env.faults.failed] == 1.0).all()  # and its LIDAR reads nothing
        assert env.faults.failed.any() and not env.faults.failed.all(), env.faults.failed
        working = ~env.faults.failed
        assert (res.obs.lidar[working] < 1.0).any()  # the others still sense
        env.reset(5)
        assert not env.faults.failed.any()  # a new episode starts with every rover working
    finally:
        env.close()


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: b["backend"])
def test_beam_dropout_loses_whole_beams(backend):
    env = make_env(config(**backend, num_envs=2, faults={"beam_dropout": 1.0}))
    try:
        assert (env.reset(1).lidar == 1.0).all()
    finally:
        env.close()
    clean, lossy = (make_env(config(**backend, num_envs=2, faults={"beam_dropout": p})) for p in (0.0, 0.4))
    try:
        a, b = clean.reset(1).lidar.reshape(2, 3, 3, -1), lossy.reset(1).lidar.reshape(2, 3, 3, -1)
        lost = (b == 1.0).all(axis=2) & ~(a == 1.0).all(axis=2)  # beams that saw something and now see nothing
        assert lost.any()
        kept = ~(b == 1.0).all(axis=2)
        np.testing.assert_array_equal(a.transpose(0, 1, 3, 2)[kept], b.transpose(0, 1, 3, 2)[kept])
    finally:
        clean.close()
        lossy.close()


def test_pose_noise_moves_only_the_policys_own_position():
    cfg = {"num_envs": 2, "features": {"position": True}}
    clean, noisy = make_env(config(**cfg)), make_env(config(**cfg, faults={"pose_noise": 2.0}))
    try:
        a, b = clean.reset(4), noisy.reset(4)
        np.testing.assert_array_equal(a.lidar, b.lidar)
        np.testing.assert_array_equal(a.positions, b.positions)  # what the critic sees stays true
        scale = np.array(clean.map_size) / 2  # the position feature is scaled to [-1, 1]
        error = (b.features - a.features) * scale
        assert 1.0 < error.std() < 3.0
    finally:
        clean.close()
        noisy.close()


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: b["backend"])
def test_faults_in_worker_shards_are_bit_identical_to_serial(backend):
    faults = {"rover_failure_rate": 0.1, "pose_noise": 0.5, "beam_dropout": 0.2}
    cfg = {**backend, "max_steps": 6, "faults": faults}
    assert_same(rollout(config(**cfg), 8), rollout(config(**cfg, workers=2), 8))


def test_faults_survive_a_state_dict_round_trip():
    cfg = config(num_envs=2, max_steps=30, faults={"rover_failure_rate": 0.2, "beam_dropout": 0.1})
    a, b = make_env(cfg), make_env(cfg)
    try:
        a.reset(9)
        steps(a, 4)
        b.reset(0)
        b.load_state_dict(a.state_dict())
        np.testing.assert_array_equal(a.faults.failed, b.faults.failed)
        for ra, rb in zip(steps(a, 5), steps(b, 5), strict=True):
            np.testing.assert_array_equal(ra.obs.lidar, rb.obs.lidar)
    finally:
        a.close()
        b.close()


def test_off_draws_nothing():
    """With every fault at zero the streams are never drawn: runs equal those of before faults existed."""
    env = make_env(config(num_envs=2))
    try:
        env.reset(2)
        before = [r.bit_generator.state for r in env.faults.rngs]
        steps(env, 3)
        assert [r.bit_generator.state for r in env.faults.rngs] == before
    finally:
        env.close()


@pytest.mark.parametrize(("faults", "says"), [
    ({"rover_failure_rate": 1.0}, "env.faults.rover_failure_rate: must lie in [0, 1)"),
    ({"beam_dropout": -0.1}, "env.faults.beam_dropout: must lie in [0, 1]"),
    ({"pose_noise": 1.0}, "env.faults.pose_noise: perturbs the policy's own-position inputs"),
    ({"rover_falure_rate": 0.1}, "did you mean 'env.faults.rover_failure_rate'"),
])
def test_bad_fault_settings_name_the_field(faults, says):
    from mjswarm.typedconfig import validate_tree

    with pytest.raises(ConfigError) as caught:
        cfg = from_dict(type(config()), {"faults": faults}, "env")
        validate_tree(cfg)
        cfg.validate()
    assert says in str(caught.value), caught.value
