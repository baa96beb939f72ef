"""Layouts: where rovers start and where targets and rocks are, as plain data.

A layout is what both backends turn into a world. Generators are seeded: ``fixed`` builds one
layout from ``layout.seed`` and reuses it every episode; ``rich`` draws new targets and rocks
at every reset (keeping a few rocks near the centre in place) and rotates the rover ring.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numba
import numpy as np

from mjswarm.typedconfig import require

MAX_TARGETS = 100_000
"""Most targets per layout (the environments hold [E, T] arrays and test every rover against every target)."""

MAX_OBSTACLES = 10_000
"""Most rocks per layout."""


@dataclass
class LayoutConfig:
    """How layouts are generated (defaults: thesis Table 1)."""

    mode: Literal["fixed", "rich"] = "fixed"
    """fixed: one layout (from ``seed``) every episode; rich: a new layout at every reset."""
    map_size: tuple[float, float] = (100.0, 100.0)
    """Map width and height in metres; the corner is at (0, 0)."""
    num_targets: int = 140
    """Targets (points of interest) per layout; some may land on rocks and be unreachable."""
    num_obstacles: int = 15
    """Rocks per layout (map walls not included)."""
    obstacle_count_range: tuple[int, int] | None = None
    """rich only: draw the rock count uniformly from [lo, hi] at each reset (None: always num_obstacles)."""
    obstacle_size: tuple[float, float] = (5.0, 5.0)
    """Width and height of each axis-aligned rock."""
    num_center_obstacles: int = 3
    """rich only: this many of the rocks sit near the centre and stay in place across resets."""
    center_obstacle_radius: float = 25.0
    """rich only: the kept rocks' centres lie within this distance of the map centre."""
    spawn_radius: float = 10.0
    """Rovers start evenly spaced on a ring of this radius around the map centre."""
    seed: int = 0
    """Seed of the fixed layout and of the kept centre rocks."""
    file: str | None = None
    """Load the fixed layout from this JSON file instead of generating it."""

    def validate(self) -> None:
        w, h = self.map_size
        require(w > 0 and h > 0, "env.layout.map_size", f"must be positive, got {list(self.map_size)}")
        require(
            math.isfinite(w) and math.isfinite(h) and max(w, h) <= 1.0e5,
            "env.layout.map_size",
            f"must lie in (0, 100000] m per side, got {list(self.map_size)}",
        )
        require(self.num_targets >= 0, "env.layout.num_targets", f"must be >= 0, got {self.num_targets}")
        require(
            self.num_targets <= MAX_TARGETS,
            "env.layout.num_targets",
            f"must be <= {MAX_TARGETS} (memory), got {self.num_targets}",
        )
        require(self.num_obstacles >= 0, "env.layout.num_obstacles", f"must be >= 0, got {self.num_obstacles}")
        require(
            self.num_obstacles <= MAX_OBSTACLES,
            "env.layout.num_obstacles",
            f"must be <= {MAX_OBSTACLES} (memory), got {self.num_obstacles}",
        )
        require(self.seed >= 0, "env.layout.seed", f"must be >= 0, got {self.seed}")
        ow, oh = self.obstacle_size
        require(
            0 < ow < w and 0 < oh < h,
            "env.layout.obstacle_size",
            f"must lie in (0, map_size) = (0, {w}) x (0, {h}), got {list(self.obstacle_size)}",
        )
        if self.obstacle_count_range is not None:
            lo, hi = self.obstacle_count_range
            require(
                0 <= lo <= hi <= MAX_OBSTACLES,
                "env.layout.obstacle_count_range",
                f"needs 0 <= lo <= hi <= {MAX_OBSTACLES}, got [{lo}, {hi}]",
            )
        require(
            0 <= self.num_center_obstacles <= self.min_obstacles,
            "env.layout.num_center_obstacles",
            f"must lie in [0, {self.min_obstacles}] (the smallest rock count), got {self.num_center_obstacles}",
        )
        require(
            0 < self.spawn_radius < min(w, h) / 2,
            "env.layout.spawn_radius",
            f"must lie in (0, {min(w, h) / 2}) so the ring fits the map, got {self.spawn_radius}",
        )
        require(self.center_obstacle_radius > 0, "env.layout.center_obstacle_radius", "must be > 0")
        if self.file is not None:
            require(
                self.mode == "fixed",
                "env.layout.file",
                f"is read in layout.mode=fixed only, but mode is {self.mode!r}: drop the file or set mode=fixed",
            )
            require(Path(self.file).is_file(), "env.layout.file", f"{self.file!r} does not exist")

    @property
    def min_obstacles(self) -> int:
        if self.mode == "rich" and self.obstacle_count_range is not None:
            return self.obstacle_count_range[0]
        return self.num_obstacles

    def check_ring(self, num_agents: int, collision_radius: float) -> None:
        """Rovers on the spawn ring must not start in contact with each other."""
        if num_agents <= 1:
            return
        chord = 2 * self.spawn_radius * math.sin(math.pi / num_agents)
        fits = max_agents_on_ring(self.spawn_radius, collision_radius)
        require(
            chord > collision_radius,
            "env.num_agents",
            f"{num_agents} rovers do not fit a spawn ring of radius {self.spawn_radius} "
            f"(neighbours {chord:.2f} m apart, collision radius {collision_radius}); allowed: 1..{fits}",
        )


def max_agents_on_ring(radius: float, collision_radius: float) -> int:
    """Largest rover count whose neighbours on the ring are farther apart than ``collision_radius``
    (closed form, then a step or two to settle rounding: no loop over the count)."""

    def fits(n: int) -> bool:
        return 2 * radius * math.sin(math.pi / n) > collision_radius

    ratio = collision_radius / (2 * radius)
    if ratio >= 1 or not fits(3):
        return 2
    n = max(2, int(math.pi / math.asin(ratio)) if ratio > 0 else 2**62)
    while n > 2 and not fits(n):
        n -= 1
    while fits(n + 1):
        n += 1
    return n


@dataclass
class Layout:
    """One world: map size, rover starts [N, 2], target centres [T, 2], rocks [K, 4] (xmin, ymin, xmax, ymax)."""

    map_size: tuple[float, float]
    agents: np.ndarray
    targets: np.ndarray
    obstacles: np.ndarray

    def __post_init__(self) -> None:
        self.map_size = (float(self.map_size[0]), float(self.map_size[1]))
        self.agents = np.asarray(self.agents, dtype=np.float64).reshape(-1, 2)
        self.targets = np.asarray(self.targets, dtype=np.float64).reshape(-1, 2)
        self.obstacles = np.asarray(self.obstacles, dtype=np.float64).reshape(-1, 4)
        if np.any(self.obstacles[:, 2] <= self.obstacles[:, 0]) or np.any(self.obstacles[:, 3] <= self.obstacles[:, 1]):
            raise ValueError("layout.obstacles: every rock needs xmin < xmax and ymin < ymax")

    def to_dict(self) -> dict:
        return {
            "map_size": list(self.map_size),
            "agents": self.agents.tolist(),
            "targets": self.targets.tolist(),
            "obstacles": self.obstacles.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> Layout:
        missing = {"map_size", "agents", "targets", "obstacles"} - set(data)
        if missing:
            raise ValueError(f"layout JSON lacks {sorted(missing)}")
        return cls(data["map_size"], data["agents"], data["targets"], data["obstacles"])

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path: str | Path) -> Layout:
        return cls.from_dict(json.loads(Path(path).read_text()))

    def reachable(self, rover_radius: float, target_radius: float) -> np.ndarray:
        """[T] bool reachability of each target (see ``reachable_targets``), memoised."""
        key = (rover_radius, target_radius)
        cache = self.__dict__.setdefault("_reachable", {})
        if key not in cache:
            cache[key] = reachable_targets(self, rover_radius, target_radius)
        return cache[key]

    def with_agents(self, agents: np.ndarray) -> Layout:
        return Layout(self.map_size, agents, self.targets.copy(), self.obstacles.copy())


def ring_positions(center: np.ndarray, radius: float, num_agents: int, rotation: float) -> np.ndarray:
    """Rover starts evenly spaced on a ring; beam/angle convention: from +x, counter-clockwise."""
    angles = rotation + 2 * np.pi * np.arange(num_agents) / num_agents
    return center + radius * np.stack([np.cos(angles), np.sin(angles)], axis=-1)


def rect_disc_overlap(rects: np.ndarray, centres: np.ndarray, radius: float) -> np.ndarray:
    """[K, M] bool: rectangle k and disc m (open discs) overlap."""
    return _rect_disc_pairs(np.asarray(rects, dtype=np.float64).reshape(-1, 4),
                            np.asarray(centres, dtype=np.float64).reshape(-1, 2), float(radius))


@numba.njit(cache=True)
def _rect_disc(x0: float, y0: float, x1: float, y1: float, cx: float, cy: float, radius: float) -> bool:
    """Rectangle (x0, y0, x1, y1) and open disc overlap: the one test behind ``rect_disc_overlap``, the rocks'
    rejection sampling and reachable targets."""
    dx = max(max(x0 - cx, 0.0), cx - x1)
    dy = max(max(y0 - cy, 0.0), cy - y1)
    return dx * dx + dy * dy < radius * radius


@numba.njit(cache=True)
def _rect_disc_pairs(rects: np.ndarray, centres: np.ndarray, radius: float) -> np.ndarray:
    out = np.empty((rects.shape[0], centres.shape[0]), dtype=np.bool_)
    for k in range(rects.shape[0]):
        for m in range(centres.shape[0]):
            out[k, m] = _rect_disc(rects[k, 0], rects[k, 1], rects[k, 2], rects[k, 3], centres[m, 0], centres[m, 1],
                                   radius)
    return out


@numba.njit(cache=True)
def _rect_hits_discs(rect: np.ndarray, centres: np.ndarray, radius: float) -> bool:
    for m in range(centres.shape[0]):
        if _rect_disc(rect[0], rect[1], rect[2], rect[3], centres[m, 0], centres[m, 1], radius):
            return True
    return False


def _sample_rocks(
    rng: np.random.Generator,
    count: int,
    cfg: LayoutConfig,
    keep_clear: np.ndarray,
    clear_radius: float,
    within: float | None = None,
    ring_clear: tuple[float, float] | None = None,
) -> np.ndarray:
    """Rejection-sample ``count`` rocks inside the map, clear of the discs ``keep_clear``."""
    w, h = cfg.map_size
    ow, oh = cfg.obstacle_size
    centre = np.array([w / 2, h / 2])
    keep_clear = np.asarray(keep_clear, dtype=np.float64)
    rocks = np.zeros((count, 4))
    for k in range(count):
        for _attempt in range(10_000):
            if within is None:
                x0 = rng.uniform(0.0, w - ow)
                y0 = rng.uniform(0.0, h - oh)
            else:
                r = within * math.sqrt(rng.uniform())
                a = rng.uniform(0, 2 * math.pi)
                x0 = np.clip(centre[0] + r * math.cos(a) - ow / 2, 0.0, w - ow)
                y0 = np.clip(centre[1] + r * math.sin(a) - oh / 2, 0.0, h - oh)
            rect = np.array([x0, y0, x0 + ow, y0 + oh])
            if len(keep_clear) and _rect_hits_discs(rect, keep_clear, clear_radius):
                continue
            if ring_clear is not None and _rect_hits_annulus(rect, centre, *ring_clear):
                continue
            rocks[k] = rect
            break
        else:
            raise ValueError(
                "could not place rocks clear of the rover starts; reduce env.layout.num_obstacles "
                "or env.layout.obstacle_size"
            )
    return rocks


def _rect_hits_annulus(rect: np.ndarray, centre: np.ndarray, r_in: float, r_out: float) -> bool:
    """Does the rectangle intersect the annulus r_in <= |p - centre| <= r_out?"""
    dx = max(rect[0] - centre[0], 0.0, centre[0] - rect[2])
    dy = max(rect[1] - centre[1], 0.0, centre[1] - rect[3])
    near = math.hypot(dx, dy)
    far = math.hypot(max(abs(rect[0] - centre[0]), abs(rect[2] - centre[0])),
                     max(abs(rect[1] - centre[1]), abs(rect[3] - centre[1])))
    return near <= r_out and far >= r_in


class LayoutGenerator:
    """Produces the layout of each episode for one environment slot."""

    def __init__(self, cfg: LayoutConfig, num_agents: int, rover_radius: float) -> None:
        self.cfg = cfg
        self.num_agents = num_agents
        self.rover_radius = rover_radius
        self._centre = np.array(cfg.map_size) / 2
        self._fixed: Layout | None = None
        self._kept_rocks = np.zeros((0, 4))
        if cfg.mode == "fixed":
            if cfg.file is not None:
                try:
                    self._fixed = Layout.load(cfg.file)
                except (ValueError, TypeError, KeyError) as exc:  # JSON and UTF-8 decode errors are ValueErrors
                    require(False, "env.layout.file", f"{cfg.file!r} is not a layout JSON file: {exc}")
                if len(self._fixed.agents) != num_agents:
                    ring = ring_positions(self._centre, cfg.spawn_radius, num_agents, 0.0)
                    self._fixed = self._fixed.with_agents(ring)
            else:
                self._fixed = self._generate(np.random.default_rng(cfg.seed), cfg.num_obstacles, kept=None)
        else:
            rng = np.random.default_rng(cfg.seed)
            ring = (cfg.spawn_radius - rover_radius, cfg.spawn_radius + rover_radius)
            self._kept_rocks = _sample_rocks(
                rng, cfg.num_center_obstacles, cfg, np.zeros((0, 2)), rover_radius,
                within=cfg.center_obstacle_radius, ring_clear=ring,
            )

    def capacity(self) -> tuple[int, int]:
        """Most targets and rocks any layout of this generator holds."""
        if self._fixed is not None:
            return len(self._fixed.targets), len(self._fixed.obstacles)
        hi = self.cfg.obstacle_count_range[1] if self.cfg.obstacle_count_range else self.cfg.num_obstacles
        return self.cfg.num_targets, max(hi, self.cfg.num_center_obstacles)

    def sample(self, rng: np.random.Generator) -> Layout:
        """The next episode's layout (the fixed one, or a fresh rich one drawn from ``rng``)."""
        if self._fixed is not None:
            return self._fixed  # shared, read-only: the env copies what it mutates
        lo, hi = self.cfg.obstacle_count_range or (self.cfg.num_obstacles, self.cfg.num_obstacles)
        count = int(rng.integers(lo, hi + 1))
        return self._generate(rng, count, kept=self._kept_rocks)

    def _generate(self, rng: np.random.Generator, count: int, kept: np.ndarray | None) -> Layout:
        cfg = self.cfg
        rotation = rng.uniform(0, 2 * np.pi)
        agents = ring_positions(self._centre, cfg.spawn_radius, self.num_agents, rotation)
        kept = np.zeros((0, 4)) if kept is None else kept
        fresh = _sample_rocks(rng, max(count - len(kept), 0), cfg, agents, self.rover_radius)
        w, h = cfg.map_size
        targets = rng.uniform([0.0, 0.0], [w, h], size=(cfg.num_targets, 2))
        return Layout(cfg.map_size, agents, targets, np.concatenate([kept, fresh], axis=0))


def reachable_targets(layout: Layout, rover_radius: float, target_radius: float) -> np.ndarray:
    """[T] bool: some legal rover centre lies within ``target_radius`` of the target.

    Legal centres keep the rover disc inside the map and off every rock. Tested on a polar
    grid of sample points in the target disc (rings every ~0.1 m), so a sliver thinner than
    that may be missed; the metric and early termination depend on it, nothing else does.
    """
    t = layout.targets
    if len(t) == 0:
        return np.zeros(0, dtype=bool)
    w, h = layout.map_size
    rocks = np.asarray(layout.obstacles, dtype=np.float64).reshape(-1, 4)
    return _any_legal_sample(np.asarray(t, dtype=np.float64), _disc_samples(float(target_radius)), float(w),
                             float(h), float(rover_radius), rocks)


@functools.cache
def _disc_samples(target_radius: float) -> np.ndarray:
    """[S, 2] offsets of the polar grid in a target disc, the centre first (``reachable_targets``); read-only."""
    radii = np.linspace(0.0, target_radius * 0.999, 11)
    pts = [np.zeros((1, 2))]
    for r in radii[1:]:
        n = max(8, int(math.ceil(2 * math.pi * r / 0.1)))
        a = np.arange(n) * 2 * math.pi / n
        pts.append(r * np.stack([np.cos(a), np.sin(a)], -1))
    offsets = np.concatenate(pts)
    offsets.flags.writeable = False
    return offsets


@numba.njit(cache=True)
def _any_legal_sample(targets: np.ndarray, offsets: np.ndarray, w: float, h: float, rover_radius: float,
                      rocks: np.ndarray) -> np.ndarray:
    """[T] bool: some sample point (target + offset, the centre first) is a legal rover centre: inside the map and
    off every rock (``rect_disc_overlap``'s test); a target stops at its first legal sample."""
    out = np.zeros(targets.shape[0], dtype=np.bool_)
    for j in range(targets.shape[0]):
        for s in range(offsets.shape[0]):
            px, py = targets[j, 0] + offsets[s, 0], targets[j, 1] + offsets[s, 1]
            if px >= rover_radius and px <= w - rover_radius and py >= rover_radius and py <= h - rover_radius:
                for k in range(rocks.shape[0]):
                    if _rect_disc(rocks[k, 0], rocks[k, 1], rocks[k, 2], rocks[k, 3], px, py, rover_radius):
                        break
                else:
                    out[j] = True
                    break
    return out
