"""Procedural Mars-like terrain: a seeded heightfield over a layout's map, drawn in NumPy.

``generate_terrain(layout, cfg)`` sums three parts on a grid of ``cfg.resolution`` spacing covering
[0, w] x [0, h] and clears the ground around every rover start:

- **hills**: white noise low-pass filtered with a Gaussian of ``1 / hill_wavelength`` cycles/m, scaled to
  ``hill_height`` standard deviation (gentle large-scale slopes);
- **craters**: ``crater_density`` per hectare, radius R drawn from ``crater_radius``; a parabolic bowl
  ``crater_depth * R`` deep rising to a rim ``crater_rim`` times as high as the bowl is deep, then an
  ejecta apron falling off as exp(-((r / R - 1) / 0.4)^2); none within ``2 R + spawn_clear_radius`` of a start;
- **roughness**: fractal noise (power ~ f^-(2 + 2 H), Hurst H = 0.8) at wavelengths from two samples
  to 4 m, scaled to ``roughness`` standard deviation;
- **spawn zones**: within ``spawn_clear_radius`` of each start, craters and roughness fade out (smoothstep
  over as far again), leaving the smooth hills: a rover starts on a gentle, even slope. (Flat plateaus
  at each start's height were tried first: between neighbouring starts of the spawn ring they left
  steps of up to 33 degrees where the hills alone have 15.)

The seed mixes ``cfg.seed`` with a hash of the layout (map, starts, targets, rocks), so a layout
always gets the same terrain. ``Terrain.height_at`` interpolates exactly as MuJoCo's heightfield
triangulates (each cell split along its (r, c)-(r + 1, c + 1) diagonal), so rovers placed, checked
and sensed from it agree with the physics to float32 precision.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mjswarm.arrays import namespace
from mjswarm.envs.terrain_config import TerrainConfig
from mjswarm.layout import Layout

HURST = 0.8
"""Hurst exponent of the roughness: Martian plains are self-affine with H ~ 0.7-0.9."""
ROUGHNESS_LONGEST = 4.0
"""Longest roughness wavelength (m); longer undulations belong to the hills."""
APRON_WIDTH = 0.4
"""Width of a crater's ejecta apron outside the rim, in rim radii (the e-folding of its Gaussian)."""


def surface_height(heights: Any, spacing: tuple[float, float], xy: Any) -> Any:
    """Height under points ``xy`` of a grid of ``heights`` sampled ``spacing`` = (dx, dy) apart, on MuJoCo's
    heightfield triangles (each cell split along its (r, c)-(r + 1, c + 1) diagonal), points clamped to the grid.
    ``heights`` [rows, cols] with ``xy`` [..., 2], or one grid per world [W, rows, cols] with ``xy`` [W, K, 2]; NumPy
    or torch (``mjswarm.arrays``), so the warp backend's mast-plane LIDAR reads each world's ground on the device."""
    xp = namespace(heights, xy)
    rows, cols = heights.shape[-2:]
    dx, dy = spacing
    fx = xp.clip(xy[..., 0] / dx, 0.0, float(cols - 1))
    fy = xp.clip(xy[..., 1] / dy, 0.0, float(rows - 1))
    c = xp.astype(xp.clip(fx, 0.0, float(cols - 2)), xp.int64)  # the last cell holds the far edge
    r = xp.astype(xp.clip(fy, 0.0, float(rows - 2)), xp.int64)
    u, v = fx - c, fy - r
    if heights.ndim == 2:
        def at(rr: Any, cc: Any) -> Any:
            return heights[rr, cc]
    else:
        world = xp.arange(heights.shape[0], device=heights.device)[:, None]

        def at(rr: Any, cc: Any) -> Any:
            return heights[world, rr, cc]
    z00, z01, z10, z11 = at(r, c), at(r, c + 1), at(r + 1, c), at(r + 1, c + 1)
    lower = z00 + u * (z01 - z00) + v * (z11 - z01)  # u >= v: triangle (r,c) (r,c+1) (r+1,c+1)
    upper = z00 + v * (z10 - z00) + u * (z11 - z10)  # u < v: triangle (r,c) (r+1,c) (r+1,c+1)
    return xp.where(u >= v, lower, upper)


@dataclass(frozen=True)
class Terrain:
    """Heights [rows, cols] in metres; sample (r, c) lies at (x, y) = (c * dx, r * dy), so row 0 is y = 0
    (MuJoCo's heightfield order) and the grid spans the map exactly."""

    heights: np.ndarray
    map_size: tuple[float, float]

    @property
    def spacing(self) -> tuple[float, float]:
        """(dx, dy) between samples."""
        rows, cols = self.heights.shape
        return self.map_size[0] / (cols - 1), self.map_size[1] / (rows - 1)

    @property
    def low(self) -> float:
        return float(self.heights.min())

    @property
    def high(self) -> float:
        return float(self.heights.max())

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """Ground height under points ``xy`` [..., 2] (clamped to the map), on MuJoCo's triangles."""
        return surface_height(self.heights, self.spacing, np.asarray(xy, dtype=np.float64))

    def span(self, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
        """(lowest, highest) ground over the rectangle [lo, hi] (x, y corners): the extremes of the samples
        of every cell it overlaps, which bound the piecewise-linear surface there."""
        dx, dy = self.spacing
        rows, cols = self.heights.shape
        c0, c1 = int(np.clip(math.floor(lo[0] / dx), 0, cols - 1)), int(np.clip(math.ceil(hi[0] / dx), 0, cols - 1))
        r0, r1 = int(np.clip(math.floor(lo[1] / dy), 0, rows - 1)), int(np.clip(math.ceil(hi[1] / dy), 0, rows - 1))
        patch = self.heights[r0:r1 + 1, c0:c1 + 1]
        return float(patch.min()), float(patch.max())

    def slopes(self) -> np.ndarray:
        """Slope angle (degrees) of every triangle of the surface, [2, rows - 1, cols - 1]."""
        h = self.heights
        dx, dy = self.spacing
        z00, z01, z10, z11 = h[:-1, :-1], h[:-1, 1:], h[1:, :-1], h[1:, 1:]
        lower = np.hypot((z01 - z00) / dx, (z11 - z01) / dy)
        upper = np.hypot((z11 - z10) / dx, (z10 - z00) / dy)
        return np.degrees(np.arctan(np.stack([lower, upper])))


def layout_seed(layout: Layout, seed: int) -> int:
    """A 64-bit seed from ``seed`` and the layout's content, the same in every process and on every machine."""
    digest = hashlib.blake2b(digest_size=8)
    digest.update(int(seed).to_bytes(8, "little"))
    for array in (np.asarray(layout.map_size), layout.agents, layout.targets, layout.obstacles):
        digest.update(np.ascontiguousarray(array, dtype="<f8").tobytes())
    return int.from_bytes(digest.digest(), "little")


def grid_shape(map_size: tuple[float, float], cfg: TerrainConfig) -> tuple[int, int]:
    """(rows, cols) of the heightfield samples of a map: the same for every layout of one map size."""
    w, h = map_size
    return math.ceil(h / cfg.resolution) + 1, math.ceil(w / cfg.resolution) + 1


def generate_terrain(layout: Layout, cfg: TerrainConfig) -> Terrain:
    """The terrain of ``layout`` (see the module docstring)."""
    rng = np.random.default_rng(layout_seed(layout, cfg.seed))
    w, h = layout.map_size
    rows, cols = grid_shape(layout.map_size, cfg)
    x, y = np.linspace(0.0, w, cols), np.linspace(0.0, h, rows)
    dx, dy = x[1] - x[0], y[1] - y[0]
    hills, rough = _noise_fields(rng, rows, cols, dx, dy, cfg)
    detail = cfg.roughness * rough
    _add_craters(detail, x, y, rng, layout, cfg)
    detail *= 1.0 - _spawn_weight(x, y, layout.agents, cfg.spawn_clear_radius)
    return Terrain(cfg.hill_height * hills + detail, (float(w), float(h)))


def _noise_fields(rng: np.random.Generator, rows: int, cols: int, dx: float, dy: float,
                  cfg: TerrainConfig) -> tuple[np.ndarray, np.ndarray]:
    """Unit-variance hills and roughness, filtered from one white-noise grid padded by a hill wavelength
    (so the FFT's periodic wrap does not tie opposite map edges together)."""
    pad_r = _fast_len(rows + math.ceil(cfg.hill_wavelength / dy))
    pad_c = _fast_len(cols + math.ceil(cfg.hill_wavelength / dx))
    spectrum = np.fft.rfft2(rng.standard_normal((pad_r, pad_c)))
    fy = np.fft.fftfreq(pad_r, dy)[:, None]
    fx = np.fft.rfftfreq(pad_c, dx)[None, :]
    f = np.hypot(fx, fy)
    hills = np.exp(-0.5 * (f * cfg.hill_wavelength) ** 2)
    band = f >= 1.0 / ROUGHNESS_LONGEST
    rough = np.where(band, np.maximum(f, 1e-12) ** -(1.0 + HURST), 0.0)

    def field(gain: np.ndarray) -> np.ndarray:
        out = np.fft.irfft2(spectrum * gain, s=(pad_r, pad_c))[:rows, :cols]
        out -= out.mean()
        std = out.std()
        return out / std if std > 0 else out

    return field(hills), field(rough)


def _fast_len(n: int) -> int:
    """The smallest 2^a 3^b 5^c >= n: FFT sizes with only small factors are several times faster."""
    best = 1 << max(n - 1, 0).bit_length()
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35
            while m < n:
                m *= 2
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best


def _crater_profile(rho: np.ndarray, depth: float, rim: float) -> np.ndarray:
    """Height of a crater at radius ``rho`` (in rim radii): parabolic bowl, sharp rim, Gaussian apron."""
    bowl = -depth + (depth + rim) * rho**2
    apron = rim * np.exp(-(((rho - 1.0) / APRON_WIDTH) ** 2))
    return np.where(rho <= 1.0, bowl, apron)


def _add_craters(z: np.ndarray, x: np.ndarray, y: np.ndarray, rng: np.random.Generator, layout: Layout,
                 cfg: TerrainConfig) -> None:
    w, h = layout.map_size
    count = round(cfg.crater_density * w * h / 1.0e4)
    lo, hi = cfg.crater_radius
    starts = layout.agents
    for _ in range(count):
        radius = rng.uniform(lo, hi)
        for _attempt in range(100):
            centre = rng.uniform((0.0, 0.0), (w, h))
            clear = 2.0 * radius + cfg.spawn_clear_radius
            if not len(starts) or np.hypot(*(starts - centre).T).min() >= clear:
                break
        else:
            continue  # no room away from the starts: this crater is left out
        depth = cfg.crater_depth * radius
        reach = radius * (1.0 + 3.0 * APRON_WIDTH)  # the apron is < 0.02% of the rim height beyond
        cs = slice(np.searchsorted(x, centre[0] - reach), np.searchsorted(x, centre[0] + reach))
        rs = slice(np.searchsorted(y, centre[1] - reach), np.searchsorted(y, centre[1] + reach))
        rho = np.hypot(x[None, cs] - centre[0], y[rs, None] - centre[1]) / radius
        z[rs, cs] += _crater_profile(rho, depth, cfg.crater_rim * depth)


def _spawn_weight(x: np.ndarray, y: np.ndarray, starts: np.ndarray, radius: float) -> np.ndarray:
    """[rows, cols]: 1 within ``radius`` of a start, smoothstep down to 0 at twice that, 0 beyond."""
    weight = np.zeros((len(y), len(x)))
    if radius <= 0:
        return weight
    reach = 2.0 * radius
    for sx, sy in starts:
        cs = slice(np.searchsorted(x, sx - reach), np.searchsorted(x, sx + reach, side="right"))
        rs = slice(np.searchsorted(y, sy - reach), np.searchsorted(y, sy + reach, side="right"))
        t = np.clip((np.hypot(x[None, cs] - sx, y[rs, None] - sy) - radius) / radius, 0.0, 1.0)
        np.maximum(weight[rs, cs], 1.0 - t * t * (3.0 - 2.0 * t), out=weight[rs, cs])
    return weight
