"""The critic's occupancy grid: coverage rules, incremental target channel, self channel."""

from __future__ import annotations

import numpy as np

from mjswarm.envs.kinematic import KinematicSwarmEnv
from mjswarm.sensing.occupancy import OccupancyRaster, self_channel
from tests.helpers import make_layout, small_env_config


def test_disc_covers_every_cell_it_overlaps():
    raster = OccupancyRaster((10.0, 10.0), (10, 10))
    # Radius 0.6 at a cell centre: its own cell and the 4 edge neighbours (0.5 away) but not
    # the diagonal ones (0.707 away).
    grid = raster.discs(np.array([[[5.5, 5.5]]]), np.array([[True]]), 0.6)[0]
    expected = np.zeros((10, 10), dtype=np.uint8)
    expected[5, 4:7] = 1
    expected[4:7, 5] = 1
    np.testing.assert_array_equal(grid, expected)
    # Radius 1 at a cell corner: the 4 cells around it; the next ring is exactly 1 away (open disc).
    grid = raster.discs(np.array([[[5.0, 5.0]]]), np.array([[True]]), 1.0)[0]
    expected = np.zeros((10, 10), dtype=np.uint8)
    expected[4:6, 4:6] = 1
    np.testing.assert_array_equal(grid, expected)


def test_small_disc_never_vanishes():
    raster = OccupancyRaster((100.0, 100.0), (25, 25))  # 4 m cells
    grid = raster.discs(np.array([[[13.3, 77.1]]]), np.array([[True]]), 0.2)[0]
    assert grid.sum() == 1 and grid[77 // 4, 13 // 4] == 1  # row = y, column = x


def test_rectangles_cover_overlapped_cells_only():
    raster = OccupancyRaster((10.0, 10.0), (10, 10))
    grid = raster.rects(np.array([[[2.0, 3.5, 5.0, 4.0]]]), np.array([[True]]))[0]
    expected = np.zeros((10, 10), dtype=np.uint8)
    expected[3, 2:5] = 1  # y in (3.5, 4.0) -> row 3; x in (2, 5) -> columns 2..4
    np.testing.assert_array_equal(grid, expected)
    assert raster.rects(np.array([[[2.0, 3.5, 5.0, 4.0]]]), np.array([[False]])).sum() == 0


def test_env_grid_channels_and_incremental_targets():
    env = KinematicSwarmEnv(small_env_config(num_agents=2))
    env.set_layout(0, make_layout([[50, 50], [80, 80]], targets=[[50.5, 50.2], [20, 20]], obstacles=[[30, 30, 35, 35]]))
    g = env.observe().grid[0]
    assert g.dtype == np.uint8 and g.shape == (3, 100, 100)
    assert g[0, 50, 50] and g[0, 80, 80] and g[0].sum() <= 2 * 16
    assert g[1, 50, 50] and g[1, 20, 20]
    assert g[2, 30:35, 30:35].all() and g[2].sum() == 25
    env.step(np.zeros((1, 2, 2)))  # rover 0 collects target 0
    g = env.observe().grid[0]
    assert not g[1, 49:52, 49:52].any() and g[1, 20, 20]


def test_self_channel_marks_only_that_rover():
    raster = OccupancyRaster((100.0, 100.0), (100, 100))
    pos = np.array([[[10.2, 10.2], [60.5, 40.5]]])
    s = self_channel(raster, pos, 1.05)
    assert s.shape == (1, 2, 100, 100)
    assert s[0, 0, 10, 10] and not s[0, 0, 40, 60]
    assert s[0, 1, 40, 60] and not s[0, 1, 10, 10]
