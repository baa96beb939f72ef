"""The MuJoCo LIDAR, through ``mj_multiRay`` (the analytic one is sensing/lidar.py): per-channel nearest
hits, the kinematic backend's semantics.

Each channel is one multi-ray call per rover restricted by geom group: rover shells (own body excluded),
target markers still uncollected (collected ones move to the never-sensed group), and rocks
plus walls, each cast in a model of its own (``mjswarm/envs/mujoco/ray_scene.py``). Beams are horizontal at
``beam_height`` and start at the rover centre.

On terrain (``env.mujoco.terrain.lidar``) the beams start ``beam_height`` above the ground under the
rover instead (``heights``): ``ground_relative`` casts them in the flat mirror scene (``World.lidar_view``),
``mast_plane`` in the terrain scene with the ground in the obstacle channel (``ground_hits``).
"""

from __future__ import annotations

from mjswarm.gl import select_gl_backend

select_gl_backend(strict=False)  # before mujoco is first imported: it binds its GL backend then

from collections.abc import Sequence  # noqa: E402
from typing import NamedTuple  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from mjswarm.sensing.lidar import beam_directions  # noqa: E402
from mjswarm.sensing.scene_index import GROUND, ROCK, ROVER, TARGET, WALL  # noqa: E402


def _groups(*groups: int) -> np.ndarray:
    mask = np.zeros(6, dtype=np.uint8)
    mask[list(groups)] = 1
    return mask


CHANNEL_GROUPS = (_groups(ROVER), _groups(TARGET), _groups(ROCK, WALL))
"""Geom groups cast against for the agents, targets and obstacles channels."""
MAST_PLANE_GROUPS = (_groups(ROVER), _groups(TARGET), _groups(ROCK, WALL, GROUND))
"""The same with the ground in the obstacle channel: terrain rising through the beam plane reads as obstacle."""


class RayChannel(NamedTuple):
    """Where one channel's beams are cast: a model, its posed data and, per rover, the body its own beams skip
    (-1: none; its shell is not in this model)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    exclude: np.ndarray
    cull: bool = False
    """Skip the cast of a rover none of whose channel geoms is within range: the planar distance from its beam
    origin to each geom's centre above range + the geom's bounding radius, the test by which mj_multiRay
    eliminates geoms anyway (planar <= 3-D distance), so the beams read nothing either way. Worth it for a few
    geoms that are often far (the other rovers)."""


class RayLidar:
    """Casts every rover's beams, one ``mj_multiRay`` per rover and channel; distances are ``inf`` where nothing
    is hit."""

    def __init__(self, num_beams: int, max_range: float, beam_height: float, ground_hits: bool = False) -> None:
        self.num_beams = num_beams
        self.max_range = float(max_range)
        self.beam_height = float(beam_height)
        self.channel_groups = MAST_PLANE_GROUPS if ground_hits else CHANNEL_GROUPS
        dirs = beam_directions(num_beams)
        self._vec = np.zeros((num_beams, 3))
        self._vec[:, :2] = dirs
        self._vec = self._vec.ravel()

    def scan(self, channels: Sequence[RayChannel], positions: np.ndarray, ground: np.ndarray | None = None
             ) -> np.ndarray:
        """[N, 3, B] hit distances from each rover centre, channel c cast in ``channels[c]`` (kinematics up to
        date) against ``channel_groups[c]``; beams at ``beam_height`` above z = 0, or above ``ground`` [N] (the
        height under each rover).

        Thread-safe for distinct data: the buffers are per call."""
        n = len(positions)
        dist = np.empty((n, 3, self.num_beams))
        geomid = np.empty((n, 3, self.num_beams), dtype=np.int32)
        pnt = np.array([0.0, 0.0, self.beam_height])
        casts = [(m, d, exclude.tolist(), groups, self._in_range(m, d, exclude, groups, positions) if cull else None)
                 for (m, d, exclude, cull), groups in zip(channels, self.channel_groups, strict=True)]
        for i in range(n):
            pnt[:2] = positions[i]
            if ground is not None:
                pnt[2] = self.beam_height + ground[i]
            for c, (model, data, exclude, groups, in_range) in enumerate(casts):
                if in_range is not None and not in_range[i]:
                    geomid[i, c] = -1
                    continue
                # flg_static=1: rocks, walls and markers live on the world body. Rows of the
                # C-contiguous buffers are written in place.
                mujoco.mj_multiRay(model, data, pnt, self._vec, groups, 1, exclude[i], geomid[i, c], dist[i, c], None,
                                   self.num_beams, self.max_range)
        return np.where(geomid >= 0, dist, np.inf)

    def _in_range(self, model: mujoco.MjModel, data: mujoco.MjData, exclude: np.ndarray, groups: np.ndarray,
                  positions: np.ndarray) -> np.ndarray:
        """[N] bool: some geom of the channel's groups, not on the rover's excluded body, may lie within range of
        its beams (``RayChannel.cull``); the margin keeps every geom mj_multiRay would keep."""
        reach = self.max_range + model.geom_rbound + 1e-6
        delta = positions[:, None, :] - data.geom_xpos[None, :, :2]
        near = (delta[..., 0] ** 2 + delta[..., 1] ** 2) <= reach ** 2
        near &= groups[np.clip(model.geom_group, 0, len(groups) - 1)].astype(bool)
        near &= model.geom_bodyid[None, :] != exclude[:, None]
        return near.any(axis=1)
