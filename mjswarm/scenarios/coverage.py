"""Coverage: map the free ground with each rover's downward-looking sensor, as a mapping swarm would.

The map is cut into a raster of ``cell``-metre cells (``OccupancyRaster``); a cell is *free* when no
rock overlaps it, and *covered* once its centre lies within ``footprint_radius`` of a rover's centre
at the start of the episode or at the end of a step. Footprints are sampled at step ends: with the
default 2 m actions consecutive 5 m footprints overlap, and the swept band loses less than 0.2 m
at its edges. The footprint is a disc that rocks do not occlude (the sensor looks down).

- **Reward**: each newly covered free cell is credited to the nearest rover covering it (lowest
  index on ties, as a target is) and is worth ``100 / free cells`` of the environment: a rover earns
  the percentage points of free area it newly covered, shared per ``env.reward_type`` like targets
  (local: its own, global: the team's, mixed: its own + ``env.mixed_weight`` x the team's), minus the
  individual collision penalty. With no collisions an episode's total reward is the coverage it added.
- **Metric** (primary): ``coverage``, the percentage of the free area covered; ``covered_area`` and
  ``free_area`` in square metres.
- **Termination**: when ``terminate_at`` percent of the free area is covered.

Layouts keep no targets: the LIDAR's target channel reads 1.0, the critic's target layer is empty
and the MuJoCo scene has no markers; rocks, rovers and motion are the env's as in exploration.

The rasters are NumPy arrays or torch tensors on a device (a device-resident core). On NumPy the footprints'
new cells are gathered sparsely and sorted to find each cell's winner (``_sweep``); elsewhere every footprint's
window is tested at once and the winners found by two scatter-minimums (distance, then rover index), with
nothing that waits on the device (``_sweep_dense``; ``tests/test_array_rules.py`` checks the two agree).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from mjswarm.arrays import add_at, min_at, namespace
from mjswarm.layout import Layout
from mjswarm.scenarios.base import EnvSettings, Metrics, Scenario, StepProgress, SwarmView
from mjswarm.sensing.occupancy import OccupancyRaster
from mjswarm.typedconfig import require

MAX_CELLS = 2000
"""Most raster cells per axis (two [E, H, W] bool masks), as for ``env.grid_cells``."""
MAX_FOOTPRINT_CELLS = 100
"""Most cells a footprint radius may span: each rover tests a (2r / cell)^2 window per step."""


@dataclass
class CoverageConfig:
    """Coverage of the free ground by the rovers' mapping footprints."""

    footprint_radius: float = 5.0
    """Radius in metres of a rover's mapping footprint, smaller than the 20 m LIDAR: a mapping camera
    resolves the ground close by. 5 m with 7 rovers and 100 steps can sweep about twice a 100 x 100 map."""
    cell: float = 1.0
    """Side in metres of the coverage raster's cells (ceil(map side / cell) cells per axis)."""
    terminate_at: float = 100.0
    """The episode terminates once this percentage of the free area is covered (100: all of it; a pocket
    enclosed by rocks keeps such an episode running to the step limit)."""

    def validate(self) -> None:
        require(self.footprint_radius > 0, "env.scenarios.coverage.footprint_radius",
                f"must be > 0, got {self.footprint_radius}")
        require(self.cell > 0, "env.scenarios.coverage.cell", f"must be > 0, got {self.cell}")
        require(self.footprint_radius <= MAX_FOOTPRINT_CELLS * self.cell, "env.scenarios.coverage.footprint_radius",
                f"must span at most {MAX_FOOTPRINT_CELLS} cells (<= {MAX_FOOTPRINT_CELLS * self.cell:g} m with "
                f"cell={self.cell:g}), got {self.footprint_radius}")
        require(0 < self.terminate_at <= 100, "env.scenarios.coverage.terminate_at",
                f"must lie in (0, 100] percent, got {self.terminate_at}")


def xp_float(counts: np.ndarray) -> np.ndarray:
    """Integer counts as float64 in their own library (torch divides integers into float32)."""
    xp = namespace(counts)
    return xp.astype(counts, xp.float64)


def raster_cells(map_size: tuple[float, float], cell: float) -> tuple[int, int]:
    """(W, H) cells of side about ``cell`` covering the map."""
    return max(1, math.ceil(map_size[0] / cell)), max(1, math.ceil(map_size[1] / cell))


class CoverageScenario(Scenario):
    """Sweep the free ground: reward for newly covered cells, metric = % of the free area covered."""

    name = "coverage"
    Config = CoverageConfig
    metrics: ClassVar[dict[str, str]] = {
        "coverage": "coverage (% of free area)",
        "covered_area": "covered area (m^2)",
        "free_area": "free area (m^2)",
    }
    primary = "coverage"
    short = "coverage"
    found_label = "cells newly covered"
    context_metrics = ("free_area",)
    state_arrays = (*Scenario.state_arrays, "free", "covered", "free_cells", "covered_cells")

    def __init__(self, env_cfg: EnvSettings, num_envs: int, max_targets: int, device: Any = None) -> None:
        super().__init__(env_cfg, num_envs, 0, device)  # layouts keep no targets
        self.raster = OccupancyRaster(env_cfg.layout.map_size, raster_cells(env_cfg.layout.map_size, self.cfg.cell))
        e = num_envs
        self.free = self._zeros((e, *self.raster.shape), bool)
        """[E, H, W] cells no rock overlaps."""
        self.covered = self._zeros((e, *self.raster.shape), bool)
        """[E, H, W] free cells covered this episode."""
        self.free_cells = self._zeros((e,), np.int64) + 1
        self.covered_cells = self._zeros((e,), np.int64)

    @classmethod
    def check_env(cls, env_cfg: EnvSettings) -> None:
        cfg = env_cfg.scenarios.coverage
        cells = raster_cells(env_cfg.layout.map_size, cfg.cell)
        require(max(cells) <= MAX_CELLS, "env.scenarios.coverage.cell",
                f"{cfg.cell:g} m gives {cells[0]} x {cells[1]} cells on the map; at most {MAX_CELLS} per axis are "
                f"allowed (cell >= {max(env_cfg.layout.map_size) / MAX_CELLS:g} m)")

    @classmethod
    def headline(cls, record: dict[str, float]) -> str:
        return f"{record['coverage']:.1f}% of the free area covered"

    def adapt_layout(self, layout: Layout) -> Layout:
        if len(layout.targets) == 0:
            return layout
        return Layout(layout.map_size, layout.agents, np.zeros((0, 2)), layout.obstacles)

    def initialize_episodes(self, env: SwarmView, env_ids: np.ndarray, metrics: Metrics) -> None:
        ids = np.asarray(env_ids)
        xp = namespace(self.free)
        self.free[ids] = self.raster.rects(env.obstacles[ids], env.obstacles_valid[ids]) == 0
        self.covered[ids] = False
        self.free_cells[ids] = xp.clip(xp.sum(self.free[ids], axis=(1, 2), dtype=xp.int64), 1, None)
        self.covered_cells[ids] = 0
        starting = self._zeros((env.num_envs,), bool)
        starting[ids] = True
        self._sweep_where(env.positions, starting)  # the start footprints are covered, for no reward
        self._write(metrics)

    def after_step(self, env: SwarmView, unstable: np.ndarray, metrics: Metrics) -> StepProgress:
        found = self._sweep_where(env.positions, ~unstable)
        self._write(metrics)
        return StepProgress(found=found, gain=found * (100.0 / xp_float(self.free_cells))[:, None])

    def terminated(self, env: SwarmView) -> np.ndarray:
        return self._percent() >= self.cfg.terminate_at

    def _percent(self) -> np.ndarray:
        return 100.0 * xp_float(self.covered_cells) / xp_float(self.free_cells)

    def _write(self, metrics: Metrics) -> None:
        """Every environment's metrics from the rasters' counts (those that did not move keep their values)."""
        cell_area = self.raster.cell[0] * self.raster.cell[1]
        metrics["coverage"][...] = self._percent()
        metrics["covered_area"][...] = xp_float(self.covered_cells) * cell_area
        metrics["free_area"][...] = xp_float(self.free_cells) * cell_area

    def _sweep_where(self, positions: np.ndarray, active: np.ndarray) -> np.ndarray:
        """Cover the footprints in the environments where ``active`` [E] holds; the cells credited to each rover,
        [E, N] int64: sparse on NumPy, dense in any other library."""
        if not isinstance(self.free, np.ndarray):
            return self._sweep_dense(positions, active)
        found = np.zeros(positions.shape[:2], dtype=np.int64)
        ids = np.flatnonzero(active)
        found[ids] = self._sweep(positions, ids)
        return found

    def _sweep(self, positions: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """Cover the free cells under the footprints of environments ``ids``; returns the newly covered
        cells credited to each rover, [len(ids), N]."""
        pos = positions[ids]
        k, n = pos.shape[:2]
        disc, row, col = self.raster.disc_cells(pos.reshape(-1, 2), self.cfg.footprint_radius, touch=False)
        local, rover = np.divmod(disc, n)
        env = ids[local]
        new = self.free[env, row, col] & ~self.covered[env, row, col]
        local, rover, env, row, col = local[new], rover[new], env[new], row[new], col[new]
        cx, cy = self.raster.cell
        d2 = ((col + 0.5) * cx - pos[local, rover, 0]) ** 2 + ((row + 0.5) * cy - pos[local, rover, 1]) ** 2
        h, w = self.raster.shape
        key = (env * h + row) * w + col
        order = np.lexsort((rover, d2, key))  # by cell, then distance, then rover index
        first = order[np.flatnonzero(np.diff(key[order], prepend=-1))]  # the winner of each cell
        self.covered[env[first], row[first], col[first]] = True
        found = np.zeros((k, n), dtype=np.int64)
        np.add.at(found, (local[first], rover[first]), 1)
        self.covered_cells[ids] += found.sum(axis=1)
        return found

    def _sweep_dense(self, positions: np.ndarray, active: np.ndarray) -> np.ndarray:
        """``_sweep`` for the environments where ``active`` [E] holds, in any array API library, over every
        rover's whole footprint window at once: each newly covered cell goes to the nearest rover covering it,
        lowest index on ties. Returns the cells credited to each rover, [E, N] int64 (0 where not active)."""
        xp = namespace(positions)
        device = positions.device
        e, n = positions.shape[:2]
        h, w = self.raster.shape
        cx, cy = self.raster.cell
        radius = self.cfg.footprint_radius
        wx = math.ceil(2 * radius / cx) + 1
        wy = math.ceil(2 * radius / cy) + 1
        px, py = positions[..., 0, None, None], positions[..., 1, None, None]  # [E, N, 1, 1]
        ix = xp.astype(xp.floor((px - radius) / cx), xp.int64) + xp.arange(wx, device=device)  # [E, N, 1, wx]
        iy = xp.astype(xp.floor((py - radius) / cy), xp.int64) + xp.reshape(xp.arange(wy, device=device), (wy, 1))
        d2 = ((ix + 0.5) * cx - px) ** 2 + ((iy + 0.5) * cy - py) ** 2  # [E, N, wy, wx], as _sweep measures
        env = xp.reshape(xp.arange(e, device=device), (e, 1, 1, 1))
        cell = (env * h + xp.clip(iy, 0, h - 1)) * w + xp.clip(ix, 0, w - 1)
        shape = cell.shape
        cell = xp.reshape(cell, (-1,))
        free, covered = xp.reshape(self.free, (-1,)), xp.reshape(self.covered, (-1,))
        new = (d2 < radius * radius) & (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h) & active[:, None, None, None]
        new = xp.reshape(new, (-1,)) & xp.take(free, cell) & ~xp.take(covered, cell)
        d2 = xp.where(new, xp.reshape(d2, (-1,)), xp.inf)
        nearest = xp.full(e * h * w, xp.inf, dtype=d2.dtype, device=device)
        min_at(nearest, cell, d2)
        rover = xp.reshape(xp.broadcast_to(xp.reshape(xp.arange(n, device=device), (1, n, 1, 1)), shape), (-1,))
        tied = new & (d2 == xp.take(nearest, cell))
        first = xp.full(e * h * w, n, dtype=xp.int64, device=device)
        min_at(first, cell, xp.where(tied, rover, n))
        won = tied & (rover == xp.take(first, cell))
        claimed = xp.zeros(e * h * w, dtype=xp.int32, device=device)
        add_at(claimed, cell, xp.astype(won, xp.int32))
        self.covered[...] = xp.reshape(covered | (claimed > 0), self.covered.shape)
        found = xp.sum(xp.reshape(xp.astype(won, xp.int64), (e, n, -1)), axis=2)
        self.covered_cells += xp.sum(found, axis=1)
        return found
