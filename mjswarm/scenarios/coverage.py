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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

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
    on_device = False  # its raster sweeps run on NumPy arrays

    def __init__(self, env_cfg: EnvSettings, num_envs: int, max_targets: int, device: Any = None) -> None:
        super().__init__(env_cfg, num_envs, 0, device)  # layouts keep no targets
        self.raster = OccupancyRaster(env_cfg.layout.map_size, raster_cells(env_cfg.layout.map_size, self.cfg.cell))
        e = num_envs
        self.free = np.zeros((e, *self.raster.shape), dtype=bool)
        """[E, H, W] cells no rock overlaps."""
        self.covered = np.zeros((e, *self.raster.shape), dtype=bool)
        """[E, H, W] free cells covered this episode."""
        self.free_cells = np.ones(e, dtype=np.int64)
        self.covered_cells = np.zeros(e, dtype=np.int64)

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
        self.free[ids] = self.raster.rects(env.obstacles[ids], env.obstacles_valid[ids]) == 0
        self.covered[ids] = False
        self.free_cells[ids] = np.maximum(self.free[ids].sum(axis=(1, 2)), 1)
        self.covered_cells[ids] = 0
        self._sweep(env.positions, ids)  # the start footprints are covered, for no reward
        self._write(metrics, ids)

    def after_step(self, env: SwarmView, unstable: np.ndarray, metrics: Metrics) -> StepProgress:
        found = np.zeros((env.num_envs, env.num_agents), dtype=np.int64)
        ids = np.flatnonzero(~unstable)
        found[ids] = self._sweep(env.positions, ids)
        self._write(metrics, ids)
        return StepProgress(found=found, gain=found * (100.0 / self.free_cells)[:, None])

    def terminated(self, env: SwarmView) -> np.ndarray:
        return self._percent() >= self.cfg.terminate_at

    def _percent(self) -> np.ndarray:
        return 100.0 * self.covered_cells / self.free_cells

    def _write(self, metrics: Metrics, ids: np.ndarray) -> None:
        cell_area = self.raster.cell[0] * self.raster.cell[1]
        metrics["coverage"][ids] = self._percent()[ids]
        metrics["covered_area"][ids] = self.covered_cells[ids] * cell_area
        metrics["free_area"][ids] = self.free_cells[ids] * cell_area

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
