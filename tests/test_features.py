"""Policy inputs beyond the LIDAR: own position, last action, time and the coverage memory."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import TINY_RUN, make_layout, small_env_config

from mjswarm.config import ConfigError, load_config
from mjswarm.envs import make_env
from mjswarm.envs.features import FeatureConfig, FeatureState

ALL_ON = dict(position=True, last_action=True, time=True, coverage=True)


def brute_force_covered(state: FeatureState, tracks: list[np.ndarray]) -> np.ndarray:
    """Cells within the radius of any position ever held, from the definition."""
    covered = np.zeros_like(state.covered)
    for pos in tracks:
        d2 = ((state.centres[None, None] - pos[:, :, None]) ** 2).sum(-1)
        covered |= (d2 <= state.cfg.coverage_radius**2).any(axis=1)
    return covered


def bin_of(dx: float, dy: float, cfg: FeatureConfig) -> int:
    """The (sector, ring) bin, sector * rings + ring, of an offset (dx, dy), from the definition."""
    width = 2 * math.pi / cfg.coverage_sectors
    sector = int(math.floor((math.atan2(dy, dx) + width / 2) / width)) % cfg.coverage_sectors
    ring = int(np.searchsorted(cfg.coverage_rings, math.hypot(dx, dy), side="right"))
    return sector * (len(cfg.coverage_rings) + 1) + ring


def brute_force_bins(state: FeatureState, positions: np.ndarray) -> np.ndarray:
    """Uncovered cells per (sector, ring) bin seen from each rover's 1 m tile centre, over the expected count."""
    cfg = state.cfg
    e, n = positions.shape[:2]
    out = np.zeros((e, n, state.num_bins))
    for i in range(e):
        for j in range(n):
            origin = np.minimum(np.floor(positions[i, j]), np.array(state.tiles) - 1) + 0.5  # edge: last tile
            for c, centre in enumerate(state.centres):
                if state.covered[i, c]:
                    continue
                out[i, j, bin_of(*(centre - origin), cfg)] += 1
    return np.minimum(out / state.expected, 1.0)


@pytest.mark.parametrize("seed", range(4))
def test_coverage_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    cfg = FeatureConfig(coverage=True, coverage_cell=float(rng.uniform(2, 9)),
                        coverage_radius=float(rng.uniform(0, 20)), coverage_sectors=int(rng.integers(1, 12)),
                        coverage_rings=(float(rng.uniform(5, 20)), 45.0))
    state = FeatureState(cfg, 3, 4, (100.0, 80.0), 2.0, 100)
    tracks = [rng.uniform(0, [100, 80], (3, 4, 2))]
    state.reset(np.arange(3), tracks[0])
    for _ in range(3):
        tracks.append(np.clip(tracks[-1] + rng.uniform(-6, 6, (3, 4, 2)), 0, [100, 80]))
        state.record_step(tracks[-1], np.zeros((3, 4, 2)))
    np.testing.assert_array_equal(state.covered, brute_force_covered(state, tracks))
    np.testing.assert_allclose(state._coverage_bins(tracks[-1]), brute_force_bins(state, tracks[-1]))


def test_features_layout_and_values():
    cfg = small_env_config(num_agents=2, max_action=2.0)
    cfg.features = FeatureConfig(**ALL_ON)
    env = make_env(cfg)
    env.set_layout(0, make_layout([[20.0, 30.0], [80.0, 30.0]], targets=[[50, 90]], obstacles=[[19, 32, 24, 36]]))
    obs = env.observe()
    assert obs.features.shape == (1, 2, 2 + 2 + 1 + 8 * 3)
    np.testing.assert_allclose(obs.features[0, 0, :2], [-0.6, -0.4], atol=1e-6)  # (20, 30) on a 100 x 100 map
    np.testing.assert_array_equal(obs.features[0, :, 2:5], 0.0)  # no action yet, no time used
    # rover 0 is sent into the rock (cancelled), rover 1 moves: both report the action they were given
    r = env.step(np.array([[[0.0, 12.0], [-1.0, 0.5]]]))
    np.testing.assert_allclose(r.obs.features[0, :, 2:4], [[0.0, 1.0], [-0.5, 0.25]])
    np.testing.assert_allclose(r.obs.features[0, :, 4], 0.01)
    assert r.info["collided"][0, 0]
    # the coverage of the west corner around rover 0 is partly gone; far east it is full
    assert 0 <= r.obs.features[0, 0, 5:].min() and r.obs.features[0, 0, 5:].max() <= 1


def test_coverage_forgets_at_reset_and_shrinks_while_exploring():
    cfg = load_config(None, ["env.num_envs=2", "env.max_steps=3", "env.features.coverage=true"])
    env = make_env(cfg.env)
    env.reset(seed=0)
    start = env.memory.covered.sum(axis=1)
    assert (start > 0).all()
    rng = np.random.default_rng(0)
    for _ in range(2):
        before = env.memory.covered.sum()
        env.step(rng.uniform(-2, 2, (2, 7, 2)))
        assert env.memory.covered.sum() >= before
    r = env.step(rng.uniform(-2, 2, (2, 7, 2)))  # step 3: truncated, auto-reset
    assert r.truncated.all()
    # only the new episodes' start ring is covered
    np.testing.assert_array_equal(env.memory.covered, brute_force_covered(env.memory, [env.positions]))
    np.testing.assert_array_equal(env.memory.last_action, 0.0)
    # the final observation of the ended episode kept its memory
    assert r.info["final_obs"].features.shape == (2, 7, 24)


def brute_force_targets(state: FeatureState, positions: np.ndarray, targets: np.ndarray, alive: np.ndarray,
                        tracks: list[np.ndarray], valid: np.ndarray) -> np.ndarray:
    """Remembered targets (ever within the radius of a rover, valid, alive) per bin, from the definition."""
    cfg = state.cfg
    known = np.zeros(alive.shape, dtype=bool)
    for pos in tracks:
        known |= (((targets[:, None] - pos[:, :, None]) ** 2).sum(-1) <= cfg.target_memory_radius**2).any(axis=1)
    known &= valid & alive
    out = np.zeros((*positions.shape[:2], state.num_bins))
    for e, i, t in np.argwhere(np.broadcast_to(known[:, None, :], (*positions.shape[:2], known.shape[1]))):
        out[e, i, bin_of(*(targets[e, t] - positions[e, i]), cfg)] += 1
    return np.minimum(out / cfg.target_memory_scale, 1.0)


@pytest.mark.parametrize("seed", range(3))
def test_target_memory_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    cfg = FeatureConfig(target_memory=True, target_memory_radius=float(rng.uniform(5, 25)),
                        target_memory_scale=float(rng.uniform(1, 5)), coverage_sectors=int(rng.integers(1, 12)),
                        coverage_rings=(float(rng.uniform(5, 20)), 45.0))
    state = FeatureState(cfg, 3, 4, (100.0, 80.0), 2.0, 100, num_targets=30)
    targets = rng.uniform(0, [100, 80], (3, 30, 2))
    valid = rng.random((3, 30)) < 0.9
    tracks = [rng.uniform(0, [100, 80], (3, 4, 2))]
    state.reset(np.arange(3), tracks[0], targets, valid)
    for _ in range(3):
        tracks.append(np.clip(tracks[-1] + rng.uniform(-6, 6, (3, 4, 2)), 0, [100, 80]))
        state.record_step(tracks[-1], np.zeros((3, 4, 2)), targets, valid)
    alive = valid & (rng.random((3, 30)) < 0.7)  # some collected since
    features = state.observe(tracks[-1], np.zeros(3, dtype=np.int64), targets, alive)
    assert features.shape == (3, 4, cfg.dim) and state.known.any()
    np.testing.assert_allclose(features, brute_force_targets(state, tracks[-1], targets, alive, tracks, valid),
                               atol=1e-6)


def test_target_memory_remembers_what_the_swarm_passed_until_it_is_collected():
    cfg = small_env_config(num_agents=2, max_action=2.0)
    cfg.features = FeatureConfig(target_memory=True, target_memory_radius=5.0)
    env = make_env(cfg)
    # rover 0 starts 2.5 m from a target, rover 1 far from everything; a second target nobody has been near
    env.set_layout(0, make_layout([[20.0, 30.0], [80.0, 80.0]], targets=[[22.5, 30], [50, 50]]))
    obs = env.observe()
    np.testing.assert_array_equal(env.memory.known[0, :2], [True, False])
    assert obs.features[0, 1].sum() > 0  # rover 1 reads the target rover 0 sensed, 69 m away from it
    r = env.step(np.array([[[2.0, 0.0], [0.0, 0.0]]]))  # rover 0 drives onto it: collected, gone from the memory
    assert r.info["found"][0, 0] == 1
    np.testing.assert_array_equal(r.obs.features[0], 0.0)
    assert env.memory.state_dict()["known"].shape == (1, env.targets.shape[1])


@pytest.mark.parametrize("seed", range(3))
def test_nearby_targets_are_the_nearest_alive_ones_in_range(seed):
    """Each rover's K slots hold, nearest first, the alive targets within range as (dx, dy) / range and a flag,
    then empty slots: checked against a loop over every rover; fewer targets than slots pad with zeros."""
    rng = np.random.default_rng(seed)
    k, reach = int(rng.integers(1, 8)), float(rng.uniform(5, 30))
    cfg = FeatureConfig(nearby_targets=k, nearby_targets_range=reach)
    e, n, t = 3, 4, int(rng.integers(2, 30))
    state = FeatureState(cfg, e, n, (100.0, 80.0), 2.0, 100, num_targets=t)
    positions = rng.uniform(0, [100, 80], (e, n, 2))
    targets = rng.uniform(0, [100, 80], (e, t, 2))
    targets[0, 1] = positions[0, 0] + [0.01 * reach, 0]  # two nearest at one distance: the lower index first
    targets[0, 0] = positions[0, 0] + [0, 0.01 * reach]
    alive = rng.random((e, t)) < 0.8
    alive[0, :2] = True
    got = state.observe(positions, np.zeros(e, dtype=np.int64), targets, alive)
    assert got.shape == (e, n, 3 * k) == (e, n, cfg.dim)
    for i in range(e):
        for j in range(n):
            d = np.hypot(*(targets[i] - positions[i, j]).T)
            near = [m for m in np.argsort(d, kind="stable") if alive[i, m] and d[m] <= reach][:k]
            want = np.zeros((k, 3))
            for slot, m in enumerate(near):
                want[slot] = [*(targets[i, m] - positions[i, j]) / reach, 1.0]
            np.testing.assert_allclose(got[i, j], want.ravel(), atol=1e-6, err_msg=f"env {i} rover {j}")
    np.testing.assert_allclose(got[0, 0, :3 * min(k, 2)], [0, 0.01, 1, 0.01, 0, 1][:3 * min(k, 2)], atol=1e-6)
    assert (got[..., 2::3] == 1).any() and (got[..., 2::3] == 0).any()


@pytest.mark.parametrize(
    ("override", "field"),
    [("env.features.coverage_cell=0", "env.features.coverage_cell"),
     ("env.features.nearby_targets=-1", "env.features.nearby_targets"),
     ("env.features.nearby_targets_range=0", "env.features.nearby_targets_range"),
     ("env.features.coverage_sectors=0", "env.features.coverage_sectors"),
     ("env.features.coverage_rings=[40,15]", "env.features.coverage_rings"),
     ("env.features.coverage_radius=-1", "env.features.coverage_radius"),
     ("env.features.target_memory_scale=0", "env.features.target_memory_scale"),
     ("env.features.target_memory_radius=-1", "env.features.target_memory_radius")],
)
def test_bad_feature_settings_name_the_field(override, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_config(None, [override])


def test_a_trained_policy_brings_its_inputs_to_any_environment(tmp_path):
    """Evaluating a policy in an env config written without features still feeds it what it was trained on."""
    from mjswarm.learn.evaluate import evaluate
    from mjswarm.learn.policy import load_policy
    from mjswarm.learn.trainer import train

    cfg = load_config("configs/default.yaml", [*TINY_RUN, "train.total_samples=120", "train.progress=false",
                                               "train.tensorboard=false"])
    assert cfg.env.features.dim > 0
    train(cfg, tmp_path / "run")
    policy = load_policy(tmp_path / "run" / "policy.pt")
    bare = load_config(None, ["env.num_agents=4", "env.max_steps=5"]).env  # features off
    result = evaluate(policy, bare, episodes=2, seed=1, trajectories=False)
    assert [r["length"] for r in result.records] == [5.0, 5.0]


@pytest.mark.parametrize("seed", range(3))
def test_the_memory_on_torch_matches_the_compiled_loops(seed):
    """FeatureState built for torch tensors (``device="cpu"``) runs the vectorised cover and counts; over random
    tracks, resets and collected targets it holds and reads exactly what the NumPy state's compiled loops do."""
    import torch

    rng = np.random.default_rng(seed)
    cfg = FeatureConfig(**ALL_ON, coverage_cell=float(rng.uniform(2, 9)), coverage_radius=float(rng.uniform(0, 20)),
                        coverage_sectors=int(rng.integers(1, 12)), coverage_rings=(float(rng.uniform(5, 20)), 45.0),
                        target_memory=True, target_memory_radius=float(rng.uniform(3, 15)),
                        nearby_targets=int(rng.integers(1, 6)), nearby_targets_range=float(rng.uniform(5, 30)))
    e, n, t, size = 5, 4, 30, (100.0, 80.0)
    host = FeatureState(cfg, e, n, size, 2.0, 100, num_targets=t)
    device = FeatureState(cfg, e, n, size, 2.0, 100, num_targets=t, device="cpu")
    assert isinstance(device.covered, torch.Tensor)
    targets = rng.uniform(0, size, (e, t, 2))
    valid = rng.random((e, t)) < 0.9
    alive = valid.copy()
    positions = rng.uniform(0, size, (e, n, 2))
    as_t = torch.from_numpy
    for state, arrays in ((host, np.asarray), (device, as_t)):
        state.reset(np.arange(e), arrays(positions), arrays(targets), arrays(valid))
    for step in range(6):
        positions = np.clip(positions + rng.uniform(-6, 6, (e, n, 2)), 0, size)
        actions = rng.uniform(-2, 2, (e, n, 2))
        alive &= rng.random((e, t)) < 0.9  # some collected
        count = np.full(e, step + 1)
        host.record_step(positions, actions, targets, valid)
        device.record_step(as_t(positions), as_t(actions), as_t(targets), as_t(valid))
        if step == 3:  # a new episode in two environments
            host.reset(np.array([1, 3]), positions, targets, valid)
            device.reset(np.array([1, 3]), as_t(positions), as_t(targets), as_t(valid))
            count[[1, 3]] = 0
        expected = host.observe(positions, count, targets, alive)
        got = device.observe(as_t(positions), as_t(count), as_t(targets), as_t(alive))
        assert isinstance(got, torch.Tensor) and got.dtype == torch.float32
        np.testing.assert_array_equal(got.numpy(), expected)
        np.testing.assert_array_equal(device.covered.numpy(), host.covered)
        np.testing.assert_array_equal(device.known.numpy(), host.known)
    assert host.covered.any() and host.known.any() and (expected[..., 5:] < 1).any()
    saved = device.state_dict()
    restored = FeatureState(cfg, e, n, size, 2.0, 100, num_targets=t, device="cpu")
    restored.load_state_dict(saved)
    np.testing.assert_array_equal(restored.covered.numpy(), host.covered)
    host_restored = FeatureState(cfg, e, n, size, 2.0, 100, num_targets=t)
    host_restored.load_state_dict(saved)  # a device state resumes on the host and back
    np.testing.assert_array_equal(host_restored.known, host.known)
