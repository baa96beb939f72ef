"""The critic's occupancy grid: coverage rules, incremental target channel, self channel."""

from __future__ import annotations

import numpy as np
import pytest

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


def test_dense_rasters_on_torch_equal_the_sparse_numpy_ones():
    """On torch tensors the discs are rasterised densely and scattered at once: counts, removals and rectangles
    equal the NumPy raster's cell for cell (uneven cells, discs over the map's edges, invalid slots)."""
    import torch

    rng = np.random.default_rng(4)
    raster = OccupancyRaster((100.0, 80.0), (60, 50))
    centres = rng.uniform(-2, [102, 82], (3, 40, 2))
    valid = rng.random((3, 40)) < 0.8
    counts = raster.discs(centres, valid, 1.3)
    t_counts = raster.discs(torch.from_numpy(centres), torch.from_numpy(valid), 1.3)
    assert t_counts.dtype == torch.uint8 and counts.max() >= 2
    np.testing.assert_array_equal(t_counts.numpy(), counts)
    gone = valid & (rng.random((3, 40)) < 0.5)
    raster.add_discs(counts, centres, gone, 1.3, -1)
    raster.add_discs(t_counts, torch.from_numpy(centres), torch.from_numpy(gone), 1.3, -1)
    np.testing.assert_array_equal(t_counts.numpy(), counts)
    lo = rng.uniform(0, [90, 70], (3, 6, 2))
    rects = np.concatenate([lo, lo + rng.uniform(0.2, 9, (3, 6, 2))], axis=-1)
    rects_valid = rng.random((3, 6)) < 0.7
    mask = raster.rects(rects, rects_valid)
    assert mask.any()
    np.testing.assert_array_equal(raster.rects(torch.from_numpy(rects), torch.from_numpy(rects_valid)).numpy(), mask)


@pytest.mark.parametrize("map_size, cells", [((100.0, 100.0), (100, 100)), ((100.0, 60.0), (50, 80))])
def test_compiled_disc_counts_equal_the_sparse_cells(map_size, cells):
    """add_discs on NumPy (one compiled loop) adds and removes exactly the cells ``disc_cells`` gathers, for discs
    partly off the map, on cell corners and of every size the tasks use, on uint8 and int32 counts."""
    raster = OccupancyRaster(map_size, cells)
    rng = np.random.default_rng(0)
    for trial in range(60):
        e, m = int(rng.integers(1, 4)), int(rng.integers(1, 40))
        centres = rng.uniform(-3, 103, (e, m, 2))
        if trial % 3 == 0:
            centres = np.round(centres)
        valid = rng.random((e, m)) < 0.8
        radius = float(rng.choice([0.5, 1.0, 1.37, 2.5, 4.0]))
        ei, di = np.nonzero(valid)
        k, row, col = raster.disc_cells(centres[ei, di], radius)
        index = (ei[k] * raster.height + row) * raster.width + col
        for dtype, sign in ((np.uint8, 1), (np.int32, -1)):
            got = np.full((e, *raster.shape), 7, dtype)
            raster.add_discs(got, centres, valid, radius, sign)
            want = np.full((e, *raster.shape), 7, dtype)
            (np.add if sign > 0 else np.subtract).at(want.reshape(-1), index, 1)
            np.testing.assert_array_equal(got, want)
