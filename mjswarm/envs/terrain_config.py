"""The ``env.mujoco.terrain`` section: the procedural heightfield of ``env.mujoco.world=terrain``.

Kept apart from ``mujoco_config`` (one idea per file) and free of MuJoCo, so validating a config
never imports it. The generator is ``mjswarm/envs/terrain.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from mjswarm.typedconfig import require

MAX_RIM_SLOPE_DEG = 30.0
"""Steepest crater wall the config accepts: a wheeled rover on the default ground (friction 1) climbs
~45 degrees in theory, but its casters and 40 N m wheels lose traction well before; 30 leaves margin."""
MAX_HILL_SLOPE_DEG = 12.0
"""Largest RMS slope of the large-scale hills the config accepts; the steepest hillside is ~3x the RMS."""
MAX_GRID_POINTS = 4_000_000
"""Most heightfield samples per layout (memory and MuJoCo's compile time)."""


@dataclass
class TerrainConfig:
    """A seeded Mars-like heightfield: large-scale hills, craters and fine roughness (heights in metres).

    Every layout gets its own terrain, drawn from a seed mixed from ``seed`` and the layout's content, so
    the same layout always stands on the same ground and every kinematic layout has its terrain version."""

    seed: int = 0
    """Mixed with the layout's hash into the terrain's seed: another value gives every layout new ground."""
    resolution: float = 0.5
    """Spacing of the heightfield samples (m). Finer costs compile time (~40k samples at 0.5 m on 100 x 100 m)."""
    hill_height: float = 0.75
    """Standard deviation of the large-scale height (m): gentle slopes, from low-pass Gaussian noise."""
    hill_wavelength: float = 50.0
    """Typical distance between hill tops (m). RMS slope ~ 2 pi hill_height / hill_wavelength (5.4 degrees
    with the defaults, the steepest hillside ~3x that)."""
    crater_density: float = 4.0
    """Craters per hectare (100 x 100 m), rounded to a count per map; 0: none."""
    crater_radius: tuple[float, float] = (4.0, 10.0)
    """Rim radius range (m); each crater's radius is drawn uniformly from it."""
    crater_depth: float = 0.1
    """Bowl depth below the surrounding ground as a fraction of the rim radius (degraded Martian craters:
    0.05-0.2)."""
    crater_rim: float = 0.3
    """Rim height above the surrounding ground as a fraction of the bowl depth. The bowl's steepest wall,
    at the rim, rises 2 crater_depth (1 + crater_rim): 14.6 degrees with the defaults."""
    roughness: float = 0.03
    """Standard deviation of the fine surface roughness (m): fractal (Hurst 0.8) noise at wavelengths from
    two samples to 4 m, like the self-affine roughness of Martian plains."""
    spawn_clear_radius: float = 3.0
    """Within this distance of each rover start the ground is the smooth hills alone (craters and roughness
    fade out over as far again, and no crater comes closer than its diameter): rovers start on an even slope."""
    lidar: Literal["ground_relative", "mast_plane"] = "ground_relative"
    """How the 36 x 3 LIDAR reads the terrain (docs/mujoco.md, "Terrain"). ground_relative: beams follow the ground
    at beam_height above it; the heightfield is removed from every channel (a 3-D LIDAR's ground
    segmentation) and the readings equal the flat world's at the same rover poses. mast_plane: one
    levelled plane at beam_height above the rover's own ground; terrain rising through the plane reads
    as obstacle, rovers, markers and rocks wholly above or below it are not seen. env.backend=warp casts
    ground_relative only (in a flat mirror of its worlds)."""

    def validate(self) -> None:
        pre = "env.mujoco.terrain"
        require(self.seed >= 0, f"{pre}.seed", f"must be >= 0, got {self.seed}")
        for name, lo, hi in (("resolution", 0.05, 10.0), ("hill_wavelength", 1.0, 1.0e5)):
            value = getattr(self, name)
            require(math.isfinite(value) and lo <= value <= hi, f"{pre}.{name}",
                    f"must lie in [{lo:g}, {hi:g}] m, got {value}")
        for name, hi in (("hill_height", 100.0), ("roughness", 1.0), ("crater_density", 1000.0),
                         ("crater_depth", 1.0), ("crater_rim", 2.0), ("spawn_clear_radius", 100.0)):
            value = getattr(self, name)
            require(math.isfinite(value) and 0.0 <= value <= hi, f"{pre}.{name}",
                    f"must lie in [0, {hi:g}], got {value}")
        lo, hi = self.crater_radius
        require(math.isfinite(hi) and 0.0 < lo <= hi <= 1.0e4, f"{pre}.crater_radius",
                f"needs 0 < lo <= hi <= 10000 m, got {list(self.crater_radius)}")
        rim = math.degrees(math.atan(2.0 * self.crater_depth * (1.0 + self.crater_rim)))
        require(rim <= MAX_RIM_SLOPE_DEG, f"{pre}.crater_depth",
                f"crater walls of {rim:.1f} degrees (2 crater_depth (1 + crater_rim)) are steeper than "
                f"{MAX_RIM_SLOPE_DEG:g}: a wheeled rover could not climb out; lower crater_depth or crater_rim")
        hills = math.degrees(math.atan(2.0 * math.pi * self.hill_height / self.hill_wavelength))
        require(hills <= MAX_HILL_SLOPE_DEG, f"{pre}.hill_height",
                f"an RMS hill slope of {hills:.1f} degrees (2 pi hill_height / hill_wavelength) is steeper than "
                f"{MAX_HILL_SLOPE_DEG:g}; lower hill_height or raise hill_wavelength")

    def check_map(self, map_size: tuple[float, float]) -> None:
        """The heightfield of a ``map_size`` map must fit in memory."""
        w, h = map_size
        points = (math.ceil(w / self.resolution) + 1) * (math.ceil(h / self.resolution) + 1)
        require(points <= MAX_GRID_POINTS, "env.mujoco.terrain.resolution",
                f"{self.resolution} m over a {w:g} x {h:g} m map gives {points} samples (at most "
                f"{MAX_GRID_POINTS}); use a coarser resolution")
