"""The ground of a scene: today's plane (world=flat) or a terrain's heightfield, and how things stand on it.

The heightfield replaces the plane under the same name, group and contact settings: geom ``ground``,
group 0 (never ray-cast by the ground-relative LIDAR, never drawn into the occupancy render),
contype/conaffinity 1 (wheels, casters and the slide rover's foot stand on it; rover shells, bit 2,
never touch it) and contact priority 1 (its friction governs every wheel contact).

Objects designed for flat ground (rocks, walls, a scenario's markers) *stand* on the terrain: an
object spanning z in [0, top] over its axis-aligned footprint sinks its base ``SINK`` below the lowest
ground under that footprint (no gap shows on a slope) and keeps its top ``top`` above the highest, so
a rock is at least ``rock_height`` tall everywhere around it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjswarm.envs.mujoco_config import MujocoConfig
from mjswarm.envs.terrain import Terrain

GROUND_GRID = 10.0
"""Render grid spacing of the ground plane in metres (visual only)."""
SINK = 0.2
"""How far (m) bases of standing objects reach below the lowest ground under them."""
HFIELD_BASE = 1.0
"""Depth (m) of the heightfield's solid below its lowest point: what pushes a sinking wheel back up."""


def add_ground(spec: mujoco.MjSpec, map_size: tuple[float, float], mj: MujocoConfig, terrain: Terrain | None,
               group: int) -> None:
    """The ground plane (``terrain`` None) or the terrain's heightfield over exactly [0, w] x [0, h], in
    geom ``group`` (scene.py's GROUND)."""
    w, h = map_size
    spec.add_material(name="ground", rgba=[0.76, 0.6, 0.45, 1], specular=0.0, shininess=0.0)  # no headlight glare
    contact = dict(group=group, contype=1, conaffinity=1, material="ground",
                   friction=[mj.ground_friction, 0.005, 0.0001], priority=1)
    if terrain is None:
        # size[2] is only the render grid spacing: a plane drawn as few quads, since a 1 m grid costs a
        # software renderer (llvmpipe) ~50-100 ms a frame; contacts and rays see an infinite plane either way.
        spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[w / 2, h / 2, 0],
                                size=[w / 2 + 5, h / 2 + 5, GROUND_GRID], **contact)
        return
    rows, cols = terrain.heights.shape
    z, size, elevation = hfield_encoding(terrain)
    spec.add_hfield(name="terrain", nrow=rows, ncol=cols, size=size, userdata=elevation)
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="terrain",
                            pos=[w / 2, h / 2, z], **contact)


def hfield_encoding(terrain: Terrain) -> tuple[float, list[float], np.ndarray]:
    """How MuJoCo is given ``terrain``: (ground geom z, heightfield size, elevation data [rows * cols] in [0, 1]).
    MuJoCo rescales the data to [0, 1] itself; heights are geom z + size[2] * data, row 0 at y = 0."""
    w, h = terrain.map_size
    low = terrain.low
    rise = max(terrain.high - low, 1e-6)  # MuJoCo needs a positive elevation range
    return low, [w / 2, h / 2, rise, HFIELD_BASE], ((terrain.heights - low) / rise).ravel()


def footprint(geom: mujoco.MjsGeom) -> tuple[np.ndarray, np.ndarray, float, float] | None:
    """(lo xy, hi xy, bottom z, top z) of an axis-aligned box or upright cylinder; None for other shapes."""
    pos, size = np.asarray(geom.pos, dtype=float), np.asarray(geom.size, dtype=float)
    if geom.type == mujoco.mjtGeom.mjGEOM_BOX:
        half, hz = size[:2], size[2]
    elif geom.type == mujoco.mjtGeom.mjGEOM_CYLINDER:
        half, hz = np.array([size[0], size[0]]), size[1]
    else:
        return None
    return pos[:2] - half, pos[:2] + half, pos[2] - hz, pos[2] + hz


def stand(geom: mujoco.MjsGeom, terrain: Terrain) -> None:
    """Put a geom designed on flat ground (z = 0) onto the terrain (module docstring); a shape without a
    box or cylinder footprint is lifted by the ground height under its centre."""
    box = footprint(geom)
    if box is None:
        geom.pos[2] += float(terrain.height_at(np.asarray(geom.pos[:2], dtype=float)))
        return
    lo, hi, bottom, top = box
    new_bottom, new_top = standing_span(bottom, top, *terrain.span(lo, hi))
    half = 0.5 * (new_top - new_bottom)
    geom.pos[2] = 0.5 * (new_top + new_bottom)
    if geom.type == mujoco.mjtGeom.mjGEOM_BOX:
        geom.size[2] = half
    else:
        geom.size[1] = half


def standing_span(bottom: float, top: float, low: float, high: float) -> tuple[float, float]:
    """(bottom, top) z of an object designed to span [bottom, top] on flat ground, standing on ground that lies
    between ``low`` and ``high`` under its footprint (module docstring)."""
    new_bottom = low - SINK if bottom <= 0.0 else bottom + high  # grounded objects reach into the ground
    return new_bottom, top + high


def vertical_span(top: float, terrain: Terrain | None) -> tuple[float, float]:
    """(bottom, top) z of an object ``top`` tall over the whole map (the walls)."""
    if terrain is None:
        return 0.0, top
    return terrain.low - SINK, terrain.high + top
