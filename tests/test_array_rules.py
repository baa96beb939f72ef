"""The task rules and the exploration scenario run on torch tensors as on NumPy arrays, value for value
(``mjswarm.arrays``): one implementation for the NumPy core and a device-resident one."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mjswarm.arrays import namespace
from mjswarm.envs.rules import agent_contacts
from mjswarm.scenarios.exploration import collect_targets
from mjswarm.scenarios.registry import SCENARIOS
from mjswarm.scenarios.sharing import REWARD_TYPES, rewards
from mjswarm.sensing.lidar import encode_lidar


def _same(numpy_out, torch_out) -> None:
    """``torch_out`` is a tensor holding exactly ``numpy_out`` (dtype included)."""
    assert isinstance(torch_out, torch.Tensor)
    back = torch_out.numpy()
    assert back.dtype == numpy_out.dtype
    np.testing.assert_array_equal(back, numpy_out)


def test_namespace_is_numpy_itself_for_numpy_and_the_array_api_for_torch():
    assert namespace(np.zeros(2), np.float32(1.0)) is np
    assert namespace(torch.zeros(2)).__name__ == "array_api_compat.torch"


def test_collect_targets_agrees_on_torch():
    rng = np.random.default_rng(0)
    e, n, t, radius = 6, 5, 40, 1.0
    positions = rng.uniform(0, 10, (e, n, 2))
    targets = rng.uniform(0, 10, (e, t, 2))
    positions[0, 1] = positions[0, 0]  # two rovers equally near the same targets: the lower index is credited
    targets[0, 0] = positions[0, 0] + [0.3, 0.0]
    alive = rng.random((e, t)) < 0.8
    alive[0, 0] = True
    found, collected = collect_targets(positions, targets, alive, radius)
    assert found.sum() == collected.sum() > 5 and found[0, 0] >= 1
    t_found, t_collected = collect_targets(torch.from_numpy(positions), torch.from_numpy(targets),
                                           torch.from_numpy(alive), radius)
    _same(found, t_found)
    _same(collected, t_collected)


def test_collect_targets_without_targets_on_torch():
    found, collected = collect_targets(torch.zeros(2, 3, 2), torch.zeros(2, 0, 2), torch.zeros(2, 0, dtype=bool), 1.0)
    assert found.shape == (2, 3) and found.dtype == torch.int64 and collected.shape == (2, 0)


@pytest.mark.parametrize("reward_type", REWARD_TYPES)
def test_rewards_agree_on_torch(reward_type):
    rng = np.random.default_rng(1)
    found = rng.integers(0, 3, (8, 7))
    collided = rng.random((8, 7)) < 0.3
    expected = rewards(found, collided, reward_type, 0.5, 0.3)
    _same(expected, rewards(torch.from_numpy(found), torch.from_numpy(collided), reward_type, 0.5, 0.3))


def test_agent_contacts_agree_on_torch():
    rng = np.random.default_rng(2)
    positions = rng.uniform(0, 6, (10, 7, 2))
    positions[0, 3] = positions[0, 2] + [0.6, 0.0]  # within a 0.7 collision radius: touching
    flags, pairs = agent_contacts(positions, 0.7)
    assert flags[0, 2] and flags[0, 3] and pairs.sum() > 5
    t_flags, t_pairs = agent_contacts(torch.from_numpy(positions), 0.7)
    _same(flags, t_flags)
    _same(pairs, t_pairs)


@pytest.mark.parametrize("occlusion", [True, False])
def test_encode_lidar_agrees_on_torch(occlusion):
    rng = np.random.default_rng(3)
    distances = rng.uniform(0, 30, (4, 7, 3, 36))
    distances[rng.random(distances.shape) < 0.4] = np.inf  # nothing in range
    distances[0, 0, :, 0] = 5.0  # a tie across channels
    expected = encode_lidar(distances, 20.0, occlusion)
    assert expected.shape == (4, 7, 108) and (expected == 1.0).any()
    _same(expected, encode_lidar(torch.from_numpy(distances), 20.0, occlusion))


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_every_scenario_state_and_hooks_on_torch_match_numpy(scenario: str):
    """Each scenario built for a device keeps its state in tensors there and its hooks (episode start,
    after_step, reward, termination) give what the NumPy scenario gives, over steps where rovers reach
    targets and sweep ground, one environment unstable; its state resumes on the host."""
    from types import SimpleNamespace

    from mjswarm.envs.config import EnvConfig
    from mjswarm.layout import LayoutGenerator
    from mjswarm.scenarios.registry import make_scenario

    cfg = EnvConfig(num_envs=3, num_agents=7, scenario=scenario)
    gen = LayoutGenerator(cfg.layout, cfg.num_agents, cfg.rover_radius)
    capacity, rocks = gen.capacity()
    host, device = make_scenario(cfg, 3, capacity), make_scenario(cfg, 3, capacity, device="cpu")
    assert all(isinstance(getattr(device, k), torch.Tensor) for k in device.state_arrays)
    rng = np.random.default_rng(0)
    layouts = [host.adapt_layout(gen.sample(rng)) for _ in range(3)]
    metrics = {k: np.zeros(3) for k in host.metrics}
    t_metrics = {k: torch.zeros(3, dtype=torch.float64) for k in host.metrics}
    obstacles, valid = np.zeros((3, rocks, 4)), np.zeros((3, rocks), bool)
    for i, layout in enumerate(layouts):
        host.load_layout(i, layout)
        device.load_layout(i, layout)
        obstacles[i, :len(layout.obstacles)], valid[i, :len(layout.obstacles)] = layout.obstacles, True
    positions = np.stack([lay.agents for lay in layouts])
    positions[0, 1] = positions[0, 0]  # two rovers on one spot: ties go to the lower index

    def views(positions):
        common = dict(cfg=cfg, num_envs=3, num_agents=7)
        return (SimpleNamespace(**common, positions=positions, obstacles=obstacles, obstacles_valid=valid),
                SimpleNamespace(**common, positions=torch.from_numpy(positions),
                                obstacles=torch.from_numpy(obstacles), obstacles_valid=torch.from_numpy(valid)))

    view, t_view = views(positions)
    host.initialize_episodes(view, np.arange(3), metrics)
    device.initialize_episodes(t_view, np.arange(3), t_metrics)
    unstable = np.array([False, True, False])
    for _ in range(40):  # rovers drift onto targets (exploration) or wander (coverage)
        if len(layouts[0].targets):
            goals = np.stack([t[rng.integers(0, len(t), 7)] for t in (lay.targets for lay in layouts)])
            positions = positions + 0.5 * (goals - positions)
        else:
            positions = np.clip(positions + rng.uniform(-2, 2, positions.shape), 0, 100)
            positions[0, 1] = positions[0, 0]
        view, t_view = views(positions)
        progress = host.after_step(view, unstable, metrics)
        t_progress = device.after_step(t_view, torch.from_numpy(unstable), t_metrics)
        collided = rng.random((3, 7)) < 0.2
        _same(progress.found, t_progress.found)
        _same(progress.gain, t_progress.gain)
        assert (progress.collected is None) == (t_progress.collected is None)
        if progress.collected is not None:
            _same(progress.collected, t_progress.collected)
        _same(host.reward(view, progress, collided), device.reward(t_view, t_progress, torch.from_numpy(collided)))
        _same(host.terminated(view), device.terminated(t_view))
    for k in metrics:
        _same(metrics[k], t_metrics[k])
    primary = metrics[host.primary]
    assert primary[0] > 10 and primary[0] > primary[1]  # progress made, none where unstable after the start
    resumed = make_scenario(cfg, 3, capacity)
    resumed.load_state_dict(device.state_dict())
    for k in host.state_arrays:
        np.testing.assert_array_equal(getattr(resumed, k), getattr(host, k), err_msg=k)


def test_the_dense_coverage_sweep_matches_the_sparse_one_on_numpy():
    """Coverage's device sweep (every footprint window at once, winners by scatter-minimums) credits the same
    cells to the same rovers as the NumPy sweep (sparse, sorted), ties and the map's edges included."""
    from mjswarm.envs.config import EnvConfig
    from mjswarm.scenarios.registry import make_scenario

    cfg = EnvConfig(num_envs=4, num_agents=5, scenario="coverage")
    sparse, dense = make_scenario(cfg, 4, 0), make_scenario(cfg, 4, 0)
    rng = np.random.default_rng(3)
    free = rng.random(sparse.free.shape) < 0.9
    for s in (sparse, dense):
        s.free[...] = free
    active = np.array([True, True, False, True])
    for _ in range(6):
        positions = rng.uniform(-3, 103, (4, 5, 2))  # footprints past the edges too
        positions[1, 2] = positions[1, 0]
        positions[3, 4] = np.round(positions[3, 4]) + [0.5, 0.0]  # a cell centre equally far from two rovers
        positions[3, 3] = positions[3, 4] + [0.0, 1.0]
        found = np.zeros((4, 5), np.int64)
        found[active] = sparse._sweep(positions, np.flatnonzero(active))
        got = dense._sweep_dense(positions, active)
        np.testing.assert_array_equal(got, found)
        np.testing.assert_array_equal(dense.covered, sparse.covered)
        np.testing.assert_array_equal(dense.covered_cells, sparse.covered_cells)
    assert found.sum() > 0 and sparse.covered.any()
