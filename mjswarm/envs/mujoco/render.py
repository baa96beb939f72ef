"""Rendered occupancy: a top-down orthographic segmentation render, max-pooled into cells.

The grid format is that of mjswarm/sensing/occupancy.py: [3, H, W] uint8 (agents, targets,
rocks), row index growing with y, column with x, a cell occupied when a shape overlaps it.
Three details make a render agree with that definition:

- One frame holds two copies of the map side by side: rovers and rocks on the left, targets
  (drawn shifted by +w) on the right, so a marker under a rover or a rock is still seen.
- Each pixel is sampled at its centre; a pixel that a shape overlaps by less than half a
  pixel would be missed, so shapes are drawn dilated by half a pixel while rendering.
- ``scale`` pixels per cell along each axis, max-pooled, keep small markers.

``mjr_readPixels`` returns rows bottom-up, which is exactly "row index grows with y".
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

from mjswarm.envs.mujoco.scene import ROCK, ROVER, TARGET, SceneIndex

_DISC_DILATION = 1.2
"""Discs grow by this many half-pixels: 1 would be exact for a pixel's inscribed circle, sqrt(2) for
its corners; 1.2 gave the best agreement with the analytic raster (IoU ~0.96 agents, ~0.98 targets)."""
_SLICES = 64
"""Cylinder segments in the occupancy render (MuJoCo's default, 28, leaves visible flats at 4 px/m)."""


class OccupancyRenderer:
    """Renders the occupancy grid of any scene built by ``build_scene`` for the same map and grid."""

    def __init__(self, model: mujoco.MjModel, map_size: tuple[float, float], cells: tuple[int, int], scale: int,
                 max_geom: int = 1000) -> None:
        self.map_size = (float(map_size[0]), float(map_size[1]))
        self.cols, self.rows = int(cells[0]), int(cells[1])
        w, h = self.map_size
        if abs(w / self.cols - h / self.rows) > 1e-9 * max(w, h):
            raise ValueError(
                f"env.occupancy=rendered needs square cells; map {w} x {h} with grid_cells "
                f"{[self.cols, self.rows]} gives {w / self.cols:g} x {h / self.rows:g} m cells"
            )
        self.scale = int(scale)
        self.pixel = w / (self.cols * self.scale)
        self.width, self.height = 2 * self.cols * self.scale, self.rows * self.scale
        if self.width > model.vis.global_.offwidth or self.height > model.vis.global_.offheight:
            raise ValueError(f"offscreen buffer {model.vis.global_.offwidth} x {model.vis.global_.offheight} "
                             f"is smaller than the {self.width} x {self.height} occupancy render")
        try:
            self._gl = mujoco.GLContext(self.width, self.height)
            self._gl.make_current()
        except Exception as exc:  # the GL backend is fixed when mujoco is first imported
            raise RuntimeError(
                f"off-screen rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r} ({exc}); set "
                "MUJOCO_GL=egl (or osmesa) before anything imports mujoco, or use env.occupancy=raster"
            ) from exc
        # Few stacks per cylinder: seen from above only the caps matter, and llvmpipe's cost
        # follows the triangle count; more slices keep the caps round.
        quality = model.vis.quality
        saved = quality.numstacks, quality.numslices
        quality.numstacks, quality.numslices = 2, _SLICES
        try:
            self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50)
        finally:
            quality.numstacks, quality.numslices = saved
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = 1
        self._scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = 1
        self._opt = mujoco.MjvOption()
        self._opt.geomgroup[:] = 0
        for group in (ROVER, ROCK, TARGET):
            self._opt.geomgroup[group] = 1
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = model.camera("occupancy").id
        self._viewport = mujoco.MjrRect(0, 0, self.width, self.height)
        self._rgb = np.zeros((self.height, self.width, 3), dtype=np.uint8)

    def render(self, model: mujoco.MjModel, data: mujoco.MjData, index: SceneIndex) -> np.ndarray:
        """[3, H, W] uint8 occupancy of the current state (kinematics must be up to date)."""
        mask = self.segment(model, data, index)
        f = self.scale
        pooled = mask[0::f]
        for k in range(1, f):
            pooled = pooled | mask[k::f]
        cols = pooled[:, 0::f]
        for k in range(1, f):
            cols = cols | pooled[:, k::f]
        left, right = cols[:, : self.cols], cols[:, self.cols:]
        grid = np.empty((3, self.rows, self.cols), dtype=np.uint8)
        grid[0] = left & 1
        grid[1] = (right >> 1) & 1
        grid[2] = (left >> 2) & 1
        return grid

    def segment(self, model: mujoco.MjModel, data: mujoco.MjData, index: SceneIndex) -> np.ndarray:
        """[rows * scale, 2 * cols * scale] uint8 class bits per pixel (agents 1, targets 2, rocks 4).

        Rows run bottom-up; the left half holds rovers and rocks, the right half targets."""
        half = 0.5 * self.pixel
        shells, targets, rocks = index.rovers.shells, index.targets, index.rocks
        size = model.geom_size
        saved = size[shells, 0].copy(), size[targets, 0].copy(), size[rocks, :2].copy()
        xpos = data.geom_xpos[targets, 0].copy()
        size[shells, 0] += half * _DISC_DILATION
        size[targets, 0] += half * _DISC_DILATION
        size[rocks, :2] += half
        data.geom_xpos[targets, 0] += self.map_size[0]
        try:
            mujoco.mjv_updateScene(model, data, self._opt, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        finally:
            size[shells, 0], size[targets, 0], size[rocks, :2] = saved
            data.geom_xpos[targets, 0] = xpos
        # Paint each geom with its class bit (agents 1, targets 2, rocks 4) as its id colour,
        # so the red channel is the class mask and pooling is a bitwise or.
        scene = self._scene
        bits = index.class_bits
        for k in range(scene.ngeom):
            geom = scene.geoms[k]
            geom.segid = bits[geom.objid] - 1
        self._gl.make_current()
        mujoco.mjr_render(self._viewport, scene, self._con)
        mujoco.mjr_readPixels(self._rgb, None, self._viewport, self._con)
        return self._rgb[..., 0]

    def close(self) -> None:
        if self._gl is not None:
            self._con.free()
            self._gl.free()
            self._gl = None
