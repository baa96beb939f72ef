"""What a rover's policy sees beyond its LIDAR: own position, last action, time, and a memory of
where the swarm has been.

A LIDAR-only policy cannot tell explored ground from unexplored: once no target is within
range, every direction looks the same. The *coverage memory* fixes that. The map is cut into
square cells; a cell is covered once any rover's centre has come within ``coverage_radius`` of
its centre this episode (the swarm shares its tracks, as a planetary swarm sharing a map
would). Each rover then reads, per (sector, ring) bin of an egocentric polar grid, how much
uncovered map lies there: the uncovered cells in the bin divided by the cells the bin's area
would hold, clipped to 1. For speed the bin of every cell is looked up in a table over 1 m
tiles of rover position (a cell's bin is computed from the centre of the rover's tile). The
encoding does not depend on the swarm size, so one policy runs with any number of rovers.

Every feature is a switch; the thesis preset turns all of them off (LIDAR only).

The memory lives in the array library it is built for (``FeatureState(..., device=...)``: NumPy by default, torch
tensors on a device for a device-resident core). On NumPy two compiled loops cover the cells and count the bins;
any other library runs the same arithmetic vectorised (``_cover_vectorised``, ``_bin_counts``; tested value
for value against the compiled loops in ``tests/test_features.py``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from mjswarm.arrays import add_at, namespace, on, restored, saved
from mjswarm.typedconfig import require

TILE = 1.0
"""Side in metres of the rover-position tiles over which the coverage bins are tabulated."""


@dataclass
class FeatureConfig:
    """Policy inputs beyond the LIDAR (all off: the thesis's 108 LIDAR values only)."""

    position: bool = False
    """The rover's own position, scaled to [-1, 1] over the map (2 values)."""
    last_action: bool = False
    """The guidance action the rover executed last step, divided by env.max_action (2 values; 0 at reset)."""
    time: bool = False
    """Fraction of the episode's step budget used so far (1 value)."""
    coverage: bool = False
    """The swarm's coverage memory: uncovered map per egocentric (sector, ring) bin (sectors x rings values)."""
    coverage_cell: float = 5.0
    """Side of a coverage cell in metres."""
    coverage_radius: float = 10.0
    """A cell is covered once a rover's centre passes this close to the cell's centre. The default is
    about where 36 beams stop missing a 1 m target (beam spacing 2 m at 11.5 m)."""
    coverage_sectors: int = 8
    """Angular sectors of the egocentric grid (the first centred on +x, counter-clockwise)."""
    coverage_rings: tuple[float, ...] = (15.0, 40.0)
    """Inner ring edges in metres; the last ring reaches the map's far corner."""
    target_memory: bool = False
    """The swarm's memory of the targets it has sensed: a target is remembered once any rover's centre comes
    within target_memory_radius of it, until it is collected; each rover reads how many remembered targets lie in
    each egocentric (sector, ring) bin of the coverage grid, over target_memory_scale, clipped to 1 (sectors x
    rings values). The planner knows every target; a swarm sharing what it sensed knows those it passed."""
    target_memory_radius: float = 10.0
    """A target is sensed, and remembered, once a rover's centre passes this close (the coverage radius: about
    where 36 beams stop missing a 1 m target)."""
    target_memory_scale: float = 4.0
    """Remembered targets in a bin that read as 1.0."""
    nearby_targets: int = 0
    """The K nearest targets within nearby_targets_range of the rover, nearest first, each as (dx, dy) / range and
    a flag that the slot holds one (3 K values; 0: off). A target detector's bearings and ranges, where the
    LIDAR's target channel gives only the nearest target per 10 degree beam: exact enough to end a step on a
    1 m target. It sees over rocks (5 m rocks hide few targets within 10 m)."""
    nearby_targets_range: float = 10.0
    """How far the target detector sees, in metres (the coverage radius: where 36 beams stop missing a 1 m
    target)."""

    def validate(self) -> None:
        require(self.coverage_cell > 0, "env.features.coverage_cell", f"must be > 0, got {self.coverage_cell}")
        require(self.coverage_radius >= 0, "env.features.coverage_radius", f"must be >= 0, got {self.coverage_radius}")
        require(
            1 <= self.coverage_sectors <= 64,
            "env.features.coverage_sectors",
            f"must lie in [1, 64], got {self.coverage_sectors}",
        )
        require(self.target_memory_radius >= 0, "env.features.target_memory_radius",
                f"must be >= 0, got {self.target_memory_radius}")
        require(self.target_memory_scale > 0, "env.features.target_memory_scale",
                f"must be > 0, got {self.target_memory_scale}")
        require(0 <= self.nearby_targets <= 64, "env.features.nearby_targets",
                f"must lie in [0, 64] targets, got {self.nearby_targets}")
        require(self.nearby_targets_range > 0, "env.features.nearby_targets_range",
                f"must be > 0, got {self.nearby_targets_range}")
        edges = list(self.coverage_rings)
        require(
            all(e > 0 for e in edges) and edges == sorted(set(edges)),
            "env.features.coverage_rings",
            f"must be positive and strictly increasing, got {edges}",
        )

    @property
    def dim(self) -> int:
        """Number of feature values per rover."""
        n = 2 * self.position + 2 * self.last_action + self.time
        bins = self.coverage_sectors * (len(self.coverage_rings) + 1)
        return n + bins * self.coverage + bins * self.target_memory + 3 * self.nearby_targets


def as_seen_by(policy: Any, env_cfg: Any) -> Any:
    """``env_cfg`` with the policy inputs a trained policy expects (its config's ``env.features``), so that a
    policy runs in any environment setting; policies without a config (random, zero) take ``env_cfg`` as is."""
    trained = getattr(getattr(policy, "config", None), "env", None)
    return env_cfg if trained is None else dataclasses.replace(env_cfg, features=trained.features)


class FeatureState:
    """Per-environment memory behind the features (the coverage grid, last actions, remembered targets) for E x N
    rovers and up to T targets."""

    def __init__(self, cfg: FeatureConfig, num_envs: int, num_agents: int, map_size: tuple[float, float],
                 max_action: float, max_steps: int, num_targets: int = 0, device: Any = None) -> None:
        """``device``: None keeps the memory in NumPy arrays; a torch device (or its name) in torch tensors there,
        which then take torch inputs."""
        self.cfg = cfg
        self.known = np.zeros((num_envs, num_targets), dtype=bool)
        """target_memory: the targets the swarm has sensed this episode (collected ones are dropped when read)."""
        self.map_size = map_size
        self.max_action = max_action
        self.max_steps = max_steps
        self.last_action = np.zeros((num_envs, num_agents, 2), dtype=np.float32)
        w, h = map_size
        gx, gy = max(1, math.ceil(w / cfg.coverage_cell)), max(1, math.ceil(h / cfg.coverage_cell))
        xs = (np.arange(gx) + 0.5) * (w / gx)
        ys = (np.arange(gy) + 0.5) * (h / gy)
        self.centres = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)  # [C, 2]
        self.covered = np.zeros((num_envs, len(self.centres)), dtype=bool)
        self.grid = (gx, gy)
        reach = (math.ceil(cfg.coverage_radius / (w / gx)) + 1, math.ceil(cfg.coverage_radius / (h / gy)) + 1)
        self.window = np.stack(
            np.meshgrid(np.arange(-reach[0], reach[0] + 1), np.arange(-reach[1], reach[1] + 1)), axis=-1
        ).reshape(-1, 2)  # cell offsets (column, row) that can hold a covered cell
        self.num_bins = cfg.coverage_sectors * (len(cfg.coverage_rings) + 1)
        outer = math.hypot(w, h)
        radii = np.array([0.0, *cfg.coverage_rings, max(outer, cfg.coverage_rings[-1] + 1.0)])
        ring_area = math.pi * np.diff(radii**2) / cfg.coverage_sectors  # area of one (sector, ring) bin
        cell_area = (w / gx) * (h / gy)
        self.expected = np.tile(ring_area / cell_area, cfg.coverage_sectors)  # indexed sector * rings + ring
        self.tiles = (max(1, math.ceil(w / TILE)), max(1, math.ceil(h / TILE)))
        self.bin_table = self._bin_table() if cfg.coverage else None  # [tiles_y * tiles_x, C]
        if device is not None:
            self._to_torch(device)

    def _to_torch(self, device: Any) -> None:
        """Every array as a torch tensor on ``device`` (the memory, its tables and its constants)."""
        for name in ("known", "last_action", "centres", "covered", "window", "expected", "bin_table"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, on(value, device))
        self._size = on(np.asarray(self.map_size, dtype=np.float64), device)
        self._edges = on(np.asarray(self.cfg.coverage_rings, dtype=np.float64), device)

    def reset(self, env_ids: np.ndarray, positions: np.ndarray, targets: np.ndarray | None = None,
              targets_valid: np.ndarray | None = None) -> None:
        """New episodes in ``env_ids``: forget the coverage, last actions and targets, cover the start cells and
        remember the targets in sensing range of the start (``targets`` [E, T, 2], ``targets_valid`` [E, T])."""
        self.covered[env_ids] = False
        self.last_action[env_ids] = 0.0
        self.known[env_ids] = False
        self._cover(env_ids, positions[env_ids])
        self._remember(env_ids, positions, targets, targets_valid)

    def state_dict(self) -> dict:
        """The memory (coverage, last actions, remembered targets) as tensors, for a bit-identical resume."""
        state = {"covered": saved(self.covered), "last_action": saved(self.last_action)}
        if self.cfg.target_memory:
            state["known"] = saved(self.known)
        return state

    def load_state_dict(self, state: dict) -> None:
        def loaded(value: Any, mine: Any, what: str) -> Any:
            if tuple(value.shape) != tuple(mine.shape):
                raise ValueError(f"saved {what} {tuple(value.shape)} does not fit {tuple(mine.shape)}")
            return restored(value, None if isinstance(mine, np.ndarray) else mine.device)

        self.covered = loaded(state["covered"], self.covered, "feature memory")
        self.last_action = loaded(state["last_action"], self.last_action, "feature memory")
        if self.cfg.target_memory:
            self.known = loaded(state["known"], self.known, "target memory")

    def record_step(self, positions: np.ndarray, actions: np.ndarray, targets: np.ndarray | None = None,
                    targets_valid: np.ndarray | None = None) -> None:
        """After a step: remember the executed actions, cover the cells around the new positions and remember
        the targets now in sensing range."""
        self.last_action[:] = actions / self.max_action
        all_envs = np.arange(positions.shape[0])
        self._cover(all_envs, positions)
        self._remember(all_envs, positions, targets, targets_valid)

    def _remember(self, env_ids: np.ndarray, positions: np.ndarray, targets: np.ndarray | None,
                  targets_valid: np.ndarray | None) -> None:
        if not self.cfg.target_memory or targets is None or targets.shape[1] == 0 or len(env_ids) == 0:
            return
        xp = namespace(positions)
        rel = targets[env_ids, None, :, :] - positions[env_ids, :, None, :]  # [e, N, T, 2]
        near = xp.any(xp.sum(rel**2, axis=-1) <= self.cfg.target_memory_radius**2, axis=1)
        self.known[env_ids] |= near & targets_valid[env_ids]

    def _cover(self, env_ids: np.ndarray, positions: np.ndarray) -> None:
        if not self.cfg.coverage or len(env_ids) == 0:
            return
        gx, gy = self.grid
        ids = np.asarray(env_ids, dtype=np.int64)
        cw, ch, r2 = self.map_size[0] / gx, self.map_size[1] / gy, self.cfg.coverage_radius**2
        if isinstance(self.covered, np.ndarray):
            _cover_cells(self.covered, ids, np.ascontiguousarray(positions, dtype=np.float64), self.window,
                         self.centres, gx, gy, cw, ch, r2)
        else:
            self._cover_vectorised(ids, positions, cw, ch, r2)

    def _cover_vectorised(self, env_ids: np.ndarray, positions: Any, cw: float, ch: float, r2: float) -> None:
        """``_cover_cells`` over whole arrays: the window's cells around every rover, covered where in reach."""
        xp = namespace(positions)
        gx, gy = self.grid
        col0 = xp.astype(xp.floor(positions[..., 0] / cw), xp.int64)[..., None]  # [A, N, 1]
        row0 = xp.astype(xp.floor(positions[..., 1] / ch), xp.int64)[..., None]
        col, row = col0 + self.window[:, 0], row0 + self.window[:, 1]  # [A, N, K]
        inside = (col >= 0) & (col < gx) & (row >= 0) & (row < gy)
        cell = xp.where(inside, row * gx + col, 0)
        dx = self.centres[:, 0][cell] - positions[..., 0:1]
        dy = self.centres[:, 1][cell] - positions[..., 1:2]
        hit = inside & (dx * dx + dy * dy <= r2)
        envs = xp.asarray(env_ids, device=cell.device)[:, None, None]
        hits = xp.zeros(self.covered.shape[0] * self.covered.shape[1], dtype=xp.int64, device=cell.device)
        keys = xp.reshape(envs * self.covered.shape[1] + cell, (-1,))
        add_at(hits, keys, xp.reshape(xp.astype(hit, xp.int64), (-1,)))
        self.covered |= xp.reshape(hits, self.covered.shape) > 0

    def observe(self, positions: np.ndarray, step_count: np.ndarray, targets: np.ndarray | None = None,
                targets_alive: np.ndarray | None = None) -> np.ndarray | None:
        """Features [E, N, dim] float32 in [-1, 1], or None when every feature is off (``targets`` [E, T, 2] and
        ``targets_alive`` [E, T]: what target_memory and nearby_targets read)."""
        cfg = self.cfg
        if cfg.dim == 0:
            return None
        xp = namespace(positions)
        e, n = positions.shape[:2]
        parts = []
        if cfg.position:
            size = np.asarray(self.map_size) if xp is np else self._size
            parts.append(2.0 * positions / size - 1.0)
        if cfg.last_action:
            parts.append(xp.astype(self.last_action, positions.dtype))  # float32 -> float64, as concatenate does
        if cfg.time:
            used = xp.astype(step_count, xp.float64) / self.max_steps
            parts.append(xp.broadcast_to(used[:, None, None], (e, n, 1)))
        if cfg.coverage:
            parts.append(self._coverage_bins(positions))
        if cfg.target_memory:
            parts.append(self._target_bins(positions, targets, targets_alive))
        if cfg.nearby_targets:
            parts.append(self._nearby_targets(positions, targets, targets_alive))
        return xp.astype(xp.concat(parts, axis=-1), xp.float32)

    def _nearby_targets(self, positions: np.ndarray, targets: np.ndarray | None,
                        targets_alive: np.ndarray | None) -> np.ndarray:
        """[E, N, 3 K]: per rover, the K nearest alive targets in range as (dx / range, dy / range, 1), nearest first
        (a stable sort: equal distances keep the target order), then (0, 0, 0) slots."""
        xp = namespace(positions)
        e, n = positions.shape[:2]
        k, reach = self.cfg.nearby_targets, self.cfg.nearby_targets_range
        device = getattr(positions, "device", None)
        if targets is None or targets.shape[1] == 0:
            return xp.zeros((e, n, 3 * k), dtype=xp.float64, device=device)
        rel = targets[:, None, :, :] - positions[:, :, None, :]  # [E, N, T, 2]
        d2 = xp.sum(rel * rel, axis=-1)
        d2 = xp.where((d2 <= reach * reach) & targets_alive[:, None, :], d2, xp.inf)
        order = xp.argsort(d2, axis=-1, stable=True)[..., :k]  # [E, N, min(K, T)]
        present = xp.isfinite(xp.take_along_axis(d2, order, axis=-1))[..., None]
        dx = xp.take_along_axis(rel[..., 0], order, axis=-1)[..., None]
        dy = xp.take_along_axis(rel[..., 1], order, axis=-1)[..., None]
        slots = xp.where(present, xp.concat([dx / reach, dy / reach, xp.ones_like(dx)], axis=-1), 0.0)
        slots = xp.reshape(slots, (e, n, -1))
        if slots.shape[-1] < 3 * k:  # fewer targets than slots
            pad = xp.zeros((e, n, 3 * k - slots.shape[-1]), dtype=slots.dtype, device=device)
            slots = xp.concat([slots, pad], axis=-1)
        return slots

    def _target_bins(self, positions: np.ndarray, targets: np.ndarray | None,
                     targets_alive: np.ndarray | None) -> np.ndarray:
        xp = namespace(positions)
        e, n = positions.shape[:2]
        if xp is not np:
            counts = self._target_counts_vectorised(positions, targets, targets_alive)
            return xp.clip(counts / self.cfg.target_memory_scale, max=1.0)
        counts = np.zeros((e, n, self.num_bins))
        if targets is not None and targets.shape[1] > 0:
            _count_remembered(self.known & targets_alive, np.ascontiguousarray(targets, dtype=np.float64),
                              np.ascontiguousarray(positions, dtype=np.float64), self.cfg.coverage_sectors,
                              np.asarray(self.cfg.coverage_rings, dtype=np.float64), counts)
        return np.minimum(counts / self.cfg.target_memory_scale, 1.0)

    def _target_counts_vectorised(self, positions: Any, targets: Any, targets_alive: Any) -> Any:
        """``_count_remembered`` over whole arrays: [E, N, bins] remembered targets per bin around each rover."""
        xp = namespace(positions)
        e, n = positions.shape[:2]
        if targets is None or targets.shape[1] == 0:
            return xp.zeros((e, n, self.num_bins), dtype=xp.float64, device=positions.device)
        sectors = self.cfg.coverage_sectors
        width = 2.0 * np.pi / sectors
        dx = targets[:, None, :, 0] - positions[:, :, None, 0]  # [E, N, T]
        dy = targets[:, None, :, 1] - positions[:, :, None, 1]
        sector = xp.astype(xp.floor((xp.atan2(dy, dx) + width / 2) / width), xp.int64) % sectors
        ring = xp.searchsorted(self._edges, xp.sqrt(dx * dx + dy * dy), side="right")
        bins = sector * (self._edges.shape[0] + 1) + ring
        remembered = xp.broadcast_to((self.known & targets_alive)[:, None, :], bins.shape)
        return _bin_counts(bins, remembered, self.num_bins)

    def _bin_table(self) -> np.ndarray:
        """Bin (sector * rings + ring) of every cell, seen from the centre of every 1 m position tile."""
        cfg = self.cfg
        tx, ty = self.tiles
        w, h = self.map_size
        xs, ys = (np.arange(tx) + 0.5) * (w / tx), (np.arange(ty) + 0.5) * (h / ty)
        origins = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 1, 2)
        rel = self.centres[None] - origins  # [tiles, C, 2]
        width = 2 * math.pi / cfg.coverage_sectors
        sector = np.floor((np.arctan2(rel[..., 1], rel[..., 0]) + width / 2) / width).astype(np.int64)
        sector %= cfg.coverage_sectors
        ring = np.searchsorted(np.asarray(cfg.coverage_rings), np.hypot(rel[..., 0], rel[..., 1]), side="right")
        dtype = np.uint8 if self.num_bins <= 256 else np.int32
        return (sector * (len(cfg.coverage_rings) + 1) + ring).astype(dtype)

    def _coverage_bins(self, positions: np.ndarray) -> np.ndarray:
        e, n = positions.shape[:2]
        tx, ty = self.tiles
        w, h = self.map_size
        if not isinstance(self.covered, np.ndarray):
            xp = namespace(positions)
            ix = xp.clip(xp.astype(positions[..., 0] * (tx / w), xp.int64), 0, tx - 1)  # truncation, as np.int64()
            iy = xp.clip(xp.astype(positions[..., 1] * (ty / h), xp.int64), 0, ty - 1)
            bins = xp.astype(self.bin_table[iy * tx + ix], xp.int64)  # [E, N, C]
            uncovered = xp.broadcast_to(~self.covered[:, None, :], bins.shape)
            return xp.clip(_bin_counts(bins, uncovered, self.num_bins) / self.expected, max=1.0)
        counts = np.zeros((e, n, self.num_bins))
        _count_uncovered(self.covered, np.ascontiguousarray(positions, dtype=np.float64), self.bin_table, tx, ty,
                         tx / w, ty / h, counts)
        return np.minimum(counts / self.expected, 1.0)


def _bin_counts(bins: Any, counted: Any, num_bins: int) -> Any:
    """[E, N, num_bins] float64: per rover, how many of its entries (``bins`` [E, N, M], where ``counted``) fall in
    each bin: one scatter-add over (rover, bin) keys (no mask selection, so nothing waits on a device)."""
    xp = namespace(bins)
    e, n = bins.shape[:2]
    rover = xp.reshape(xp.arange(e * n, device=bins.device), (e, n, 1))
    counts = xp.zeros(e * n * num_bins, dtype=xp.float64, device=bins.device)
    add_at(counts, xp.reshape(rover * num_bins + bins, (-1,)), xp.reshape(xp.astype(counted, xp.float64), (-1,)))
    return xp.reshape(counts, (e, n, num_bins))


# The two loops of every step, compiled: per rover only the cells of a window around it can be covered, and
# its bins are counted in one pass over the map's cells (NumPy needed [E, N, C] temporaries for both).
@numba.njit(cache=True)
def _cover_cells(covered, env_ids, positions, window, centres, gx, gy, cw, ch, r2):
    """covered[env_ids[a], cell] = True for the cells within sqrt(r2) of each rover of positions[a]."""
    for a in range(env_ids.shape[0]):
        for i in range(positions.shape[1]):
            px = positions[a, i, 0]
            py = positions[a, i, 1]
            col0 = np.int64(np.floor(px / cw))
            row0 = np.int64(np.floor(py / ch))
            for k in range(window.shape[0]):
                col = col0 + window[k, 0]
                row = row0 + window[k, 1]
                if col < 0 or col >= gx or row < 0 or row >= gy:
                    continue
                cell = row * gx + col
                dx = centres[cell, 0] - px
                dy = centres[cell, 1] - py
                if dx * dx + dy * dy <= r2:
                    covered[env_ids[a], cell] = True


@numba.njit(cache=True)
def _count_uncovered(covered, positions, bin_table, tx, ty, sx, sy, counts):
    """counts[e, i, bin] = uncovered cells in each bin seen from rover i's position tile."""
    for e in range(positions.shape[0]):
        for i in range(positions.shape[1]):
            ix = min(max(np.int64(positions[e, i, 0] * sx), 0), tx - 1)
            iy = min(max(np.int64(positions[e, i, 1] * sy), 0), ty - 1)
            bins = bin_table[iy * tx + ix]
            for c in range(bins.shape[0]):
                if not covered[e, c]:
                    counts[e, i, bins[c]] += 1.0


@numba.njit(cache=True)
def _count_remembered(known, targets, positions, sectors, edges, counts):
    """counts[e, i, bin] = remembered targets in each (sector, ring) bin around rover i (bins as _bin_table's)."""
    width = 2.0 * np.pi / sectors
    rings = edges.shape[0] + 1
    for e in range(positions.shape[0]):
        for i in range(positions.shape[1]):
            for t in range(targets.shape[1]):
                if not known[e, t]:
                    continue
                dx = targets[e, t, 0] - positions[e, i, 0]
                dy = targets[e, t, 1] - positions[e, i, 1]
                sector = np.int64(np.floor((np.arctan2(dy, dx) + width / 2) / width)) % sectors
                r = np.sqrt(dx * dx + dy * dy)
                ring = 0
                while ring < edges.shape[0] and edges[ring] <= r:
                    ring += 1
                counts[e, i, sector * rings + ring] += 1.0
