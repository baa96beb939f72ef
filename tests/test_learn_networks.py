"""Network shapes and parameter counts (thesis Tables A.1 and A.2)."""

from __future__ import annotations

import numpy as np
import torch

from mjswarm.config import load_config
from mjswarm.learn.networks import (
    Actor,
    LidarCritic,
    SharedGridCritic,
    ThesisCNNCritic,
    count_parameters,
    self_channel,
)
from mjswarm.sensing.occupancy import OccupancyRaster
from mjswarm.sensing.occupancy import self_channel as np_self_channel


def thesis(name: str = "mappo_mixed_fixed"):
    return load_config(f"configs/thesis/{name}.yaml")


def batch(b: int, n: int, hw: tuple[int, int] = (100, 100)):
    g = torch.Generator().manual_seed(0)
    lidar = torch.rand(b, n, 108, generator=g)
    pos = 10 + 80 * torch.rand(b, n, 2, generator=g)
    grid = (torch.rand(b, 3, *hw, generator=g) < 0.05).to(torch.uint8)
    return lidar, pos, grid


def test_thesis_actor_matches_table_a1():
    cfg = thesis()
    actor = Actor(108, cfg.algo)
    assert count_parameters(actor) == 11_266  # the fixed variance is a buffer, not a parameter
    assert [m.out_features for m in actor.net if isinstance(m, torch.nn.Linear)] == [64, 64, 2]
    assert all(isinstance(m, torch.nn.ReLU) for m in actor.net[1::2])
    assert torch.allclose(actor.log_std.exp() ** 2, torch.full((2,), 0.5))
    assert not any(p is actor.log_std for p in actor.parameters())
    dist = actor.dist(torch.rand(5, 7, 108))
    assert dist.mean.shape == (5, 7, 2)


def test_thesis_cnn_critic_matches_table_a2():
    cfg = thesis()
    critic = ThesisCNNCritic((100, 100), (100.0, 100.0), 1.05, cfg.algo)
    assert count_parameters(critic) == 498_313
    convs = [m for m in critic.conv if isinstance(m, torch.nn.Conv2d)]
    assert [c.out_channels for c in convs] == [16, 32, 64, 128, 256]
    assert [count_parameters(c) for c in convs] == [592, 4_640, 18_496, 73_856, 295_168]
    assert all(c.kernel_size == (3, 3) and c.stride == (1, 1) and c.padding == (0, 0) for c in convs)
    fcs = [m for m in critic.fc if isinstance(m, torch.nn.Linear)]
    assert [count_parameters(f) for f in fcs] == [102_500, 3_030, 31]
    lidar, pos, grid = batch(2, 3)
    assert critic(lidar, pos, grid).shape == (2, 3)


def test_ippo_lidar_critic():
    cfg = thesis("ippo_mixed_fixed")
    critic = LidarCritic(108, cfg.algo)
    assert count_parameters(critic) == 108 * 64 + 64 + 64 * 64 + 64 + 64 + 1
    lidar, pos, _ = batch(4, 7)
    assert critic(lidar, pos, None).shape == (4, 7)


def test_self_channel_matches_the_numpy_raster():
    pos = np.array([[[10.3, 20.7], [55.0, 55.0], [0.5, 99.6]]], dtype=np.float32)
    ref = np_self_channel(OccupancyRaster((100.0, 100.0), (100, 100)), pos, 1.05)[0]
    ours = self_channel(torch.as_tensor(pos[0]), (100, 100), (100.0, 100.0), 1.05).numpy()
    np.testing.assert_array_equal(ours, ref)


def test_shared_critic_encodes_the_grid_once_per_env_step():
    cfg = load_config("configs/default.yaml")
    critic = SharedGridCritic(108, (100, 100), (100.0, 100.0), cfg.algo)
    seen = []
    critic.trunk.register_forward_hook(lambda m, i, o: seen.append(i[0].shape[0]))
    for n in (3, 7, 15):
        lidar, pos, grid = batch(4, n)
        v = critic(lidar, pos, grid)
        assert v.shape == (4, n)
    assert seen == [4, 4, 4]  # conv batch = env steps, whatever the number of rovers
    # the agent-specific part matters: two rovers in the same grid get different values
    lidar, pos, grid = batch(1, 2)
    assert not torch.isclose(critic(lidar, pos, grid)[0, 0], critic(lidar, pos, grid)[0, 1])


def test_pooled_shared_critic_prepares_the_grid_once():
    cfg = load_config("configs/default.yaml", ["algo.shared_critic_pool=5", "algo.shared_critic_stem=2",
                                               "algo.shared_critic_channels=[8,16]"])
    critic = SharedGridCritic(108, (100, 100), (100.0, 100.0), cfg.algo)
    lidar, pos, grid = batch(3, 4)
    prepared = critic.prepare_grid(grid.numpy())
    assert prepared.shape == (3, 3, 20, 20) and prepared.dtype == np.float32
    ref = torch.nn.functional.avg_pool2d(grid.float(), 5)
    np.testing.assert_allclose(prepared, ref.numpy(), atol=1e-6)  # the occupied fraction of each 5 x 5 block
    v_raw, v_prep = critic(lidar, pos, grid), critic(lidar, pos, torch.from_numpy(prepared))
    torch.testing.assert_close(v_raw, v_prep)
    # a grid that the factor does not divide: empty padding, as avg_pool2d's ceil mode
    odd = (torch.rand(2, 3, 33, 47) < 0.3).to(torch.uint8)
    critic_odd = SharedGridCritic(108, (33, 47), (47.0, 33.0), cfg.algo)
    np.testing.assert_allclose(critic_odd.prepare_grid(odd.numpy()),
                               torch.nn.functional.avg_pool2d(odd.float(), 5, ceil_mode=True).numpy(), atol=1e-6)
