"""Step distances on a layout under the kinematic motion rule, for the privileged planner.

A guidance action moves a rover by at most ``max_action`` per axis and is cancelled when its end
disc overlaps a rock or leaves the map; only the end of a move is checked. On a grid of cells
``max_action / CELLS_PER_STEP`` wide, moves between free cell centres are therefore 8-connected
hops of up to ``CELLS_PER_STEP`` cells, and the Chebyshev breadth-first distance in cells divided by
``CELLS_PER_STEP`` is the number of guidance steps (up to the grid's resolution).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjswarm.layout import Layout, rect_disc_overlap

CELLS_PER_STEP = 2
"""Grid cells per max_action: 2 gives 1 m cells for the thesis's 2 m actions (a cell centre lies within
0.71 m of any point of its cell, inside the 1 m collection radius)."""

EDGE_MARGIN = 1e-3
"""How far inside the legal edge (m) a goal by the map edge is put."""


@dataclass
class StepGrid:
    """The free cells of one layout and breadth-first distances (in cells) from each target."""

    cell: float
    """Cell width (m)."""
    centres: np.ndarray
    """[H, W, 2] cell centres (x, y)."""
    free: np.ndarray
    """[H, W] bool: a rover centred on the cell is legal (inside the map, off every rock)."""
    goals: np.ndarray
    """[T, 2] where a rover ends to collect each target: the target itself, or the nearest point inside the
    map for a target by the edge (reachable by a rover whose disc touches the edge)."""
    fields: np.ndarray
    """[T, H, W] float: cells from each target's goal cells (free cells within the collection radius, and
    where there are none, those next to its goal point), inf where unreachable."""

    def index(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, column) of the cells holding points ``xy`` [..., 2] (clipped to the grid)."""
        h, w = self.free.shape
        col = np.clip((xy[..., 0] / self.cell).astype(np.int64), 0, w - 1)
        row = np.clip((xy[..., 1] / self.cell).astype(np.int64), 0, h - 1)
        return row, col


def step_grid(layout: Layout, rover_radius: float, target_radius: float, max_action: float) -> StepGrid:
    """Free cells and per-target distance fields of ``layout`` (one batched breadth-first search)."""
    cell = max_action / CELLS_PER_STEP
    w, h = layout.map_size
    nx, ny = max(1, math.ceil(w / cell)), max(1, math.ceil(h / cell))
    xs, ys = (np.arange(nx) + 0.5) * cell, (np.arange(ny) + 0.5) * cell
    centres = np.stack(np.meshgrid(xs, ys), axis=-1)  # [H, W, 2]
    flat = centres.reshape(-1, 2)
    free = (flat[:, 0] >= rover_radius) & (flat[:, 0] <= w - rover_radius)
    free &= (flat[:, 1] >= rover_radius) & (flat[:, 1] <= h - rover_radius)
    if len(layout.obstacles):
        free &= ~rect_disc_overlap(layout.obstacles, flat, rover_radius).any(axis=0)
    free = free.reshape(ny, nx)
    targets = layout.targets
    # A margin inside the edge: actions are float32, and a move ending a rounding error outside is cancelled.
    inner = rover_radius + EDGE_MARGIN
    goals = np.clip(targets, inner, [w - inner, h - inner]).reshape(-1, 2)
    d2 = ((centres[None] - targets[:, None, None, :]) ** 2).sum(-1)  # [T, H, W]
    within = (d2 < target_radius * target_radius) & free[None]
    # A target by the edge may have no free cell centre within reach: start from the cells next to its goal.
    beside = np.abs(centres[None] - goals[:, None, None, :]).max(-1) <= cell
    frontier = within | (beside & free[None] & ~within.any(axis=(1, 2))[:, None, None])
    fields = np.where(frontier, 0.0, np.inf)
    seen = frontier.copy()
    distance = 0
    while frontier.any():
        distance += 1
        grown = _dilate(frontier) & free[None] & ~seen
        fields[grown] = distance
        seen |= grown
        frontier = grown
    return StepGrid(cell, centres, free, goals, fields)


def _dilate(mask: np.ndarray) -> np.ndarray:
    """8-neighbour dilation of [T, H, W] masks (no wrap-around)."""
    out = mask.copy()
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    rows = out.copy()
    out[:, :, 1:] |= rows[:, :, :-1]
    out[:, :, :-1] |= rows[:, :, 1:]
    return out
