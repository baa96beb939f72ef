"""MuJoCo occupancy: top-down orthographic segmentation renders, max-pooled into cells.

The grid format is that of mjswarm/sensing/occupancy.py: [3, H, W] uint8 (agents, targets,
rocks), row index growing with y, column with x, a cell occupied when a shape overlaps it.
Details that make a render agree with that definition:

- Two passes: rovers and rocks (they never overlap) in one, target markers in the other, so a
  marker under a rover or a rock is still seen. Markers never move, so their pass is redrawn
  only when a marker was collected or the episode restarted (``render_targets``).
- Each pixel is sampled at its centre; a shape overlapping a pixel by less than half a pixel
  would be missed, so shapes are drawn grown by a pixel square: boxes by half a pixel per
  side, rover discs as four copies offset by (+-half, +-half) pixel (exact to ~7 mm), markers
  (140 of them, redrawn when one is collected) as one disc grown by 1.2 half-pixels.
- ``scale`` pixels per cell along each axis, max-pooled, keep small markers.
- Each geom is painted with its class bit as id colour (agents 1, targets 2, rocks 4): the
  red channel is the class mask and pooling is a bitwise or.

``mjr_readPixels`` returns rows bottom-up, which is exactly "row index grows with y".
"""

from __future__ import annotations

import os

from mjswarm.gl import context_closed, context_opened, select_gl_backend

select_gl_backend(strict=False)  # before mujoco is first imported: it binds its GL backend then

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from mjswarm.sensing.scene_index import ROCK, ROVER, TARGET, SceneIndex  # noqa: E402

_SLICES = 32
"""Cylinder segments in the occupancy render: the caps' flats stay under 5 mm for 1 m discs."""
_MARKER_DILATION = 1.2
"""Markers grow by this many half-pixels (one copy each; four offset copies, as for rovers, would
quadruple the marker pass): between a pixel's inscribed circle (1) and its corners (sqrt(2)),
the value that agreed best with the analytic raster (IoU ~0.98)."""


def _groups(*groups: int) -> mujoco.MjvOption:
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = 0
    for group in groups:
        opt.geomgroup[group] = 1
    return opt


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
        self.width, self.height = self.cols * self.scale, self.rows * self.scale
        if self.width > model.vis.global_.offwidth or self.height > model.vis.global_.offheight:
            raise ValueError(f"offscreen buffer {model.vis.global_.offwidth} x {model.vis.global_.offheight} "
                             f"is smaller than the {self.width} x {self.height} occupancy render")
        try:
            self._gl = mujoco.GLContext(self.width, self.height)
            context_opened()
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
        self._moving = _groups(ROVER, ROCK)
        self._markers = _groups(TARGET)
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._cam.fixedcamid = model.camera("occupancy").id
        self._viewport = mujoco.MjrRect(0, 0, self.width, self.height)
        self._rgb = np.zeros((self.height, self.width, 3), dtype=np.uint8)

    def render(self, model: mujoco.MjModel, data: mujoco.MjData, index: SceneIndex,
               targets: np.ndarray | None = None) -> np.ndarray:
        """[3, H, W] uint8 occupancy of the current state (kinematics must be up to date).

        ``targets`` [H, W] reuses an earlier ``render_targets`` result (markers do not move)."""
        grid = np.empty((3, self.rows, self.cols), dtype=np.uint8)
        bits = self._pool(self._segment(model, data, index, self._moving, offset_discs=True))
        grid[0] = bits & 1
        grid[2] = (bits >> 2) & 1
        grid[1] = self.render_targets(model, data, index) if targets is None else targets
        return grid

    def render_targets(self, model: mujoco.MjModel, data: mujoco.MjData, index: SceneIndex) -> np.ndarray:
        """[H, W] uint8 cells covered by the markers still shown."""
        return (self._pool(self._segment(model, data, index, self._markers, offset_discs=False)) >> 1) & 1

    def _pool(self, mask: np.ndarray) -> np.ndarray:
        f = self.scale
        rows = mask[0::f]
        for k in range(1, f):
            rows = rows | mask[k::f]
        cells = rows[:, 0::f]
        for k in range(1, f):
            cells = cells | rows[:, k::f]
        return cells

    def _segment(self, model: mujoco.MjModel, data: mujoco.MjData, index: SceneIndex,
                 opt: mujoco.MjvOption, offset_discs: bool) -> np.ndarray:
        """[rows * scale, cols * scale] uint8 class bits per pixel, rows bottom-up."""
        half = 0.5 * self.pixel
        rocks, targets = index.rocks, index.targets
        size = model.geom_size
        saved = size[rocks, :2].copy(), size[targets, 0].copy()
        size[rocks, :2] += half  # a box grown by half a pixel: exactly the pixels it overlaps
        size[targets, 0] += half * _MARKER_DILATION
        try:
            mujoco.mjv_updateScene(model, data, opt, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        finally:
            size[rocks, :2], size[targets, 0] = saved
        self._paint(index, half if offset_discs else 0.0)
        self._gl.make_current()
        mujoco.mjr_render(self._viewport, self._scene, self._con)
        mujoco.mjr_readPixels(self._rgb, None, self._viewport, self._con)
        return self._rgb[..., 0]

    def _paint(self, index: SceneIndex, half: float) -> None:
        """Id colours = class bits; each disc drawn at the four (+-half, +-half) offsets.

        The union of those copies is the disc grown by a pixel square (to within
        half^2 / 2r, ~7 mm), so a pixel is lit exactly when the disc overlaps it."""
        scene = self._scene
        bits, discs = index.class_bits, index.is_disc
        n = count = scene.ngeom
        copies = []
        for k in range(n):
            geom = scene.geoms[k]
            geom.segid = bits[geom.objid] - 1  # id colour = segid + 1 = class bit (0: background)
            if half and discs[geom.objid]:
                copies.append(k)
        if n + 3 * len(copies) > scene.maxgeom:
            raise RuntimeError(f"occupancy scene holds {scene.maxgeom} geoms, needs {n + 3 * len(copies)}")
        for k in copies:
            geom = scene.geoms[k]
            size, pos, mat, rgba = geom.size.copy(), geom.pos.copy(), geom.mat.ravel().copy(), geom.rgba.copy()
            for dx, dy in ((half, half), (half, -half), (-half, half)):
                extra = scene.geoms[count]
                mujoco.mjv_initGeom(extra, geom.type, size, pos + (dx, dy, 0.0), mat, rgba)
                extra.objtype, extra.objid, extra.category, extra.segid = (
                    geom.objtype, geom.objid, geom.category, geom.segid)
                count += 1
            geom.pos[0] -= half
            geom.pos[1] -= half
        scene.ngeom = count

    def close(self) -> None:
        if self._gl is not None:
            self._con.free()
            self._gl.free()
            context_closed()
            self._gl = None
