"""The critic's occupancy grid, rasterised analytically.

A cell is occupied by a shape when the shape overlaps the cell (not only its centre), so a
target of radius 1 never vanishes on a 1 m grid. Grids are ``[E, 3, H, W]`` uint8 with
channels (agents, targets, rocks), row index growing with y and column with x. The
agent-specific "self" channel is made on demand from positions.

The grids are NumPy arrays or, for a device-resident core, torch tensors (``mjswarm.arrays``): on NumPy each
disc's window of cells is tested and counted in one compiled loop (``_scatter_discs``, the test of
``disc_cells``), elsewhere every disc's window is rasterised densely and scattered at once, with nothing that
waits on the device (``tests/test_occupancy.py`` checks they agree).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from mjswarm.arrays import add_at, namespace


class OccupancyRaster:
    """Rasterises discs and rectangles onto a W x H cell grid covering the map."""

    def __init__(self, map_size: tuple[float, float], grid_cells: tuple[int, int]) -> None:
        self.map_size = (float(map_size[0]), float(map_size[1]))
        self.width, self.height = int(grid_cells[0]), int(grid_cells[1])
        self.cell = (self.map_size[0] / self.width, self.map_size[1] / self.height)

    @property
    def shape(self) -> tuple[int, int]:
        return self.height, self.width

    def disc_cells(self, centres: np.ndarray, radius: float,
                   touch: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cells overlapped by discs: returns (disc index, row, col) of every covered cell.

        centres [M, 2]. Each disc is tested against the fixed window of cells its bounding box
        can touch, so the work is M x window, with no loop over discs. ``touch=False`` keeps only
        the cells whose centre lies inside a disc (an unbiased raster of its area, for measuring).
        """
        cx, cy = self.cell
        wx = int(math.ceil(2 * radius / cx)) + 1
        wy = int(math.ceil(2 * radius / cy)) + 1
        x0 = np.floor((centres[:, 0] - radius) / cx).astype(np.int64)
        y0 = np.floor((centres[:, 1] - radius) / cy).astype(np.int64)
        ix = x0[:, None, None] + np.arange(wx)[None, None, :]  # [M, 1, wx]
        iy = y0[:, None, None] + np.arange(wy)[None, :, None]  # [M, wy, 1]
        if touch:  # the cell's point nearest to the disc centre
            qx = np.clip(centres[:, 0, None, None], ix * cx, (ix + 1) * cx)
            qy = np.clip(centres[:, 1, None, None], iy * cy, (iy + 1) * cy)
        else:
            qx, qy = (ix + 0.5) * cx, (iy + 0.5) * cy
        inside = (qx - centres[:, 0, None, None]) ** 2 + (qy - centres[:, 1, None, None]) ** 2 < radius * radius
        inside &= (ix >= 0) & (ix < self.width) & (iy >= 0) & (iy < self.height)
        m, r, c = np.nonzero(inside)
        return m, iy[m, r, 0], ix[m, 0, c]

    def discs(self, centres: np.ndarray, valid: np.ndarray, radius: float) -> np.ndarray:
        """[E, H, W] uint8 count of discs covering each cell; centres [E, M, 2], valid [E, M]."""
        xp = namespace(centres)
        e, m = valid.shape
        out = xp.zeros((e, self.height, self.width), dtype=xp.uint8, device=getattr(centres, "device", None))
        self.add_discs(out, centres, valid, radius, +1)
        return out

    def add_discs(self, counts: np.ndarray, centres: np.ndarray, valid: np.ndarray, radius: float, sign: int) -> None:
        """Add (sign=+1) or remove (-1) the footprints of the valid discs to per-cell counts [E, H, W]."""
        if not isinstance(counts, np.ndarray):
            return self._add_discs_dense(counts, centres, valid, radius, sign)
        _scatter_discs(counts, np.ascontiguousarray(centres, dtype=np.float64), np.ascontiguousarray(valid),
                       float(radius), self.cell[0], self.cell[1], int(sign))

    def _add_discs_dense(self, counts, centres, valid, radius: float, sign: int) -> None:
        """``add_discs`` with every disc's window of cells rasterised at once: the same overlap test as
        ``disc_cells`` (touch), one scatter of the cells' counts, no data-dependent shapes."""
        xp = namespace(centres)
        device = centres.device
        cx, cy = self.cell
        wx = int(math.ceil(2 * radius / cx)) + 1
        wy = int(math.ceil(2 * radius / cy)) + 1
        px, py = centres[..., 0, None, None], centres[..., 1, None, None]  # [E, M, 1, 1]
        ix = xp.astype(xp.floor((px - radius) / cx), xp.int64) + xp.arange(wx, device=device)  # [E, M, 1, wx]
        iy = xp.astype(xp.floor((py - radius) / cy), xp.int64) + xp.reshape(xp.arange(wy, device=device), (wy, 1))
        qx = xp.clip(px, ix * cx, (ix + 1) * cx)
        qy = xp.clip(py, iy * cy, (iy + 1) * cy)
        inside = (qx - px) ** 2 + (qy - py) ** 2 < radius * radius  # [E, M, wy, wx]
        inside &= (ix >= 0) & (ix < self.width) & (iy >= 0) & (iy < self.height) & valid[..., None, None]
        e = counts.shape[0]
        env = xp.reshape(xp.arange(e, device=device), (e, 1, 1, 1))
        cell = (env * self.height + xp.clip(iy, 0, self.height - 1)) * self.width + xp.clip(ix, 0, self.width - 1)
        delta = xp.zeros(e * self.height * self.width, dtype=xp.int32, device=device)
        add_at(delta, xp.reshape(cell, (-1,)), xp.reshape(xp.astype(inside, xp.int32), (-1,)))
        delta = xp.astype(xp.reshape(delta, counts.shape), counts.dtype)
        counts[...] = counts + delta if sign > 0 else counts - delta

    def rects(self, rects: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """[E, H, W] uint8 mask of cells overlapped by rectangles; rects [E, K, 4], valid [E, K]."""
        xp = namespace(rects)
        device = getattr(rects, "device", None)
        cx, cy = self.cell
        xs = xp.astype(xp.arange(self.width, device=device), xp.float64) * cx
        ys = xp.astype(xp.arange(self.height, device=device), xp.float64) * cy
        # Open overlap: cell [x, x + cx) meets (xmin, xmax).
        col = (xs[None, None, :] + cx > rects[..., 0:1]) & (xs[None, None, :] < rects[..., 2:3])
        row = (ys[None, None, :] + cy > rects[..., 1:2]) & (ys[None, None, :] < rects[..., 3:4])
        row &= valid[..., None]
        overlaps = xp.matmul(xp.matrix_transpose(xp.astype(row, xp.int32)), xp.astype(col, xp.int32))  # [E, H, W]
        return xp.astype(overlaps > 0, xp.uint8)


def self_channel(raster: OccupancyRaster, positions: np.ndarray, radius: float) -> np.ndarray:
    """[E, N, H, W] uint8: each rover's own disc, the agent-specific critic channel."""
    e, n, _ = positions.shape
    out = np.zeros((e * n, raster.height, raster.width), dtype=np.uint8)
    k, row, col = raster.disc_cells(positions.reshape(-1, 2), radius)
    out[k, row, col] = 1
    return out.reshape(e, n, raster.height, raster.width)


@numba.njit(cache=True)
def _scatter_discs(counts: np.ndarray, centres: np.ndarray, valid: np.ndarray, radius: float, cx: float, cy: float,
                   sign: int) -> None:
    """``OccupancyRaster.add_discs`` on NumPy: counts [E, H, W] += sign at every cell a valid disc (centres [E, M,
    2], valid [E, M]) overlaps, by ``disc_cells``' test (touch) in the same floating-point operations."""
    height, width = counts.shape[1], counts.shape[2]
    wx = int(math.ceil(2 * radius / cx)) + 1
    wy = int(math.ceil(2 * radius / cy)) + 1
    for e in range(valid.shape[0]):
        for m in range(valid.shape[1]):
            if not valid[e, m]:
                continue
            px, py = centres[e, m, 0], centres[e, m, 1]
            x0 = int(math.floor((px - radius) / cx))
            y0 = int(math.floor((py - radius) / cy))
            for iy in range(max(y0, 0), min(y0 + wy, height)):
                qy = min(max(py, iy * cy), (iy + 1) * cy)  # the cell's point nearest to the disc centre
                for ix in range(max(x0, 0), min(x0 + wx, width)):
                    qx = min(max(px, ix * cx), (ix + 1) * cx)
                    dx, dy = qx - px, qy - py
                    if dx * dx + dy * dy < radius * radius:
                        counts[e, iy, ix] += sign
