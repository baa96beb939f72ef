"""Terrain on the warp backend: every world on its own heightfield, with what stands on it, and the flat mirror
the ground-relative LIDAR casts in.

MuJoCo Warp keeps one pool of elevation data per model but batches each geom's heightfield id per world
(``geom_dataid``). So the scene is compiled with one heightfield per world, all of the terrain grid's shape
(``terrain.grid_shape``: the same for every layout of a map), and world i's ground reads the i-th. A world that
takes a layout gets that layout's terrain (``generate_terrain``, drawn as the mujoco backend draws it): its
elevation data and size go into its heightfield, its ground geom takes its height and bounds, and its rocks,
markers and walls stand on it by ``ground.py``'s rule, so each world's static geoms are those of the mujoco
backend's compiled scene of the same layout (``tests/test_warp_terrain.py`` compares them field by field).

The ground-relative LIDAR (``env.mujoco.terrain.lidar``) reads the world as flat ground at the same rover poses.
``FlatMirror`` is that flat world as a second batched model: the flat scene of the same slots, its rocks and
markers written per world as the physics' are, its rovers posed from the physics' x, y and heading before each
scan (``RoverJoints.flat_qpos``), as ``World.lidar_view`` poses its mirror on the mujoco backend.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco.ground import hfield_encoding, standing_span, vertical_span
from mjswarm.envs.mujoco.rover import RoverJoints
from mjswarm.envs.terrain import Terrain, generate_terrain, grid_shape
from mjswarm.layout import Layout
from mjswarm.sensing.scene_index import SceneIndex


def zero_terrain(map_size: tuple[float, float], cfg: EnvConfig) -> Terrain:
    """Level ground on the terrain grid of ``map_size``: what the pool's scene is compiled on (every world's own
    terrain replaces it when the world takes a layout)."""
    return Terrain(np.zeros(grid_shape(map_size, cfg.mujoco.terrain)), (float(map_size[0]), float(map_size[1])))


def add_heightfields(spec: mujoco.MjSpec, num_worlds: int) -> None:
    """Heightfields 1 .. num_worlds - 1 beside the scene's own ("terrain", world 0's), of its grid and size."""
    first = spec.hfield("terrain")
    level = np.zeros(first.nrow * first.ncol)
    for i in range(1, num_worlds):
        spec.add_hfield(name=f"terrain{i}", nrow=first.nrow, ncol=first.ncol, size=list(first.size), userdata=level)


class TerrainPool:
    """Writes each world's terrain into its heightfield and stands its static geoms on it (module docstring)."""

    def __init__(self, wp, host_model: mujoco.MjModel, model, index: SceneIndex, cfg: EnvConfig) -> None:
        """``model``: the batched MuJoCo Warp model of ``host_model`` (compiled with ``add_heightfields``),
        ``geom_dataid`` batched per world."""
        import torch

        self.cfg = cfg
        self.ground = host_model.geom("ground").id
        num_worlds = model.geom_dataid.shape[0]
        if host_model.nhfield != num_worlds:
            raise ValueError(f"the pool's scene has {host_model.nhfield} heightfields for {num_worlds} worlds")
        dataid = model.geom_dataid.numpy()
        dataid[:, self.ground] = np.arange(num_worlds)  # world i stands on heightfield i
        model.geom_dataid.assign(wp.array(dataid, dtype=int))
        self._adr = host_model.hfield_adr.copy()
        self._count = int(host_model.hfield_nrow[0] * host_model.hfield_ncol[0])
        self._elevation = wp.to_torch(model.hfield_data)
        self._size = wp.to_torch(model.hfield_size)
        self._torch = torch
        self.index = index
        self.rock_height = cfg.mujoco.rock_height
        """The rocks' height above the ground under them, and the walls' above the highest ground (scene.py)."""
        self.marker_height = cfg.mujoco.marker_height

    def terrain(self, layout: Layout) -> Terrain:
        """The layout's terrain, as the mujoco backend draws it."""
        return generate_terrain(layout, self.cfg.mujoco.terrain)

    def write(self, world: int, terrain: Terrain, layout: Layout, geom_xpos: np.ndarray, size: np.ndarray,
              aabb: np.ndarray, rbound: np.ndarray) -> None:
        """``terrain`` into heightfield ``world`` (on the device), and the world's ground, walls, rocks and markers
        stood on it in the batch's static arrays (``geom_xpos``, ``size``, ``aabb``, ``rbound``: [E, ngeom, ...]
        host copies, the layout's x, y already written)."""
        z, hsize, elevation = hfield_encoding(terrain)
        adr = int(self._adr[world])
        torch = self._torch
        self._elevation[adr:adr + self._count] = torch.as_tensor(elevation, dtype=self._elevation.dtype)
        self._size[world] = torch.as_tensor(hsize, dtype=self._size.dtype)
        g = self.ground
        rise, base = hsize[2], hsize[3]
        # MuJoCo's bounds of a heightfield geom (user_model.cc): the solid from -base to +rise about its frame
        geom_xpos[world, g, 2] = z
        size[world, g] = (hsize[0], hsize[1], rise / 4 + base / 2)
        aabb[world, g] = ((0.0, 0.0, (rise - base) / 2), (hsize[0], hsize[1], (rise + base) / 2))
        rbound[world, g] = np.sqrt(hsize[0] ** 2 + hsize[1] ** 2 + max(rise, base) ** 2)
        bottom, top = vertical_span(self.rock_height, terrain)
        for wall in self.index.walls:
            self._stand(world, wall, bottom, top, geom_xpos, size, aabb, rbound, axis=2)
        xy, half = geom_xpos[world, :, :2], aabb[world, :, 1, :2]
        # rocks are boxes (height in size z), markers upright cylinders (size[1]), both grounded on flat ground
        for geoms, height, axis in ((self.index.rocks[:len(layout.obstacles)], self.rock_height, 2),
                                    (self.index.targets[:len(layout.targets)], self.marker_height, 1)):
            for g in geoms:
                spans = terrain.span(xy[g] - half[g], xy[g] + half[g])
                self._stand(world, g, *standing_span(0.0, height, *spans), geom_xpos, size, aabb, rbound, axis=axis)

    @staticmethod
    def _stand(world: int, geom: int, bottom: float, top: float, geom_xpos: np.ndarray, size: np.ndarray,
               aabb: np.ndarray, rbound: np.ndarray, axis: int) -> None:
        """A box (``axis`` 2: size z) or upright cylinder (``axis`` 1) spanning [bottom, top] in z."""
        half = 0.5 * (top - bottom)
        geom_xpos[world, geom, 2] = 0.5 * (top + bottom)
        size[world, geom, axis] = half
        aabb[world, geom, 1, 2] = half
        extent = aabb[world, geom, 1]
        # MuJoCo's bounding spheres: a box's half diagonal, a cylinder's sqrt(radius^2 + half height^2)
        rbound[world, geom] = np.linalg.norm(extent) if axis == 2 else np.hypot(extent[0], half)

    @staticmethod
    def placer(rovers: RoverJoints, terrain: Terrain) -> RoverJoints:
        """``rovers`` placing on ``terrain`` (``RoverJoints.place``): a world's rovers start on its own ground."""
        placing = copy.copy(rovers)
        placing.terrain = terrain
        return placing


class FlatMirror:
    """The flat world the ground-relative LIDAR casts in, one per physics world (module docstring)."""

    def __init__(self, wp, mjw, host_model: mujoco.MjModel, index: SceneIndex, num_worlds: int) -> None:
        import torch

        self.host_model, self.index = host_model, index
        self.model = mjw.put_model(host_model, batch_sizes={"geom_size": num_worlds, "geom_aabb": num_worlds,
                                                            "geom_rbound": num_worlds})
        self.data = mjw.make_data(host_model, nworld=num_worlds, nconmax=1, njmax=1)  # never stepped: no contacts
        self._mjw = mjw
        self._qpos = wp.to_torch(self.data.qpos)
        device = self._qpos.device
        rovers = index.rovers
        self._home = torch.as_tensor(rovers.home, device=device, dtype=torch.float64)
        address, _ = rovers.flat_qpos(np.zeros((len(rovers.bodies), 2)), np.zeros(len(rovers.bodies)))
        self._address = torch.as_tensor(address.ravel(), device=device)

    def pose(self, xy, yaw) -> None:
        """Rovers at the physics' planar poses (xy [E, N, 2], yaw [E, N] float64 torch tensors), kinematics done."""
        _, value = self.index.rovers.flat_qpos(xy, yaw, self._home)
        self._qpos[:, self._address] = value.reshape(value.shape[0], -1).to(self._qpos.dtype)
        self._mjw.kinematics(self.model, self.data)
