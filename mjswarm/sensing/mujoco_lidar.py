"""The MuJoCo LIDAR, through ``mj_multiRay`` (the analytic one is sensing/lidar.py): per-channel nearest
hits, the kinematic backend's semantics.

Each channel is one multi-ray call restricted by geom group: rover shells (own body excluded),
target markers still uncollected (collected ones move to the never-sensed group), and rocks
plus walls. Beams are horizontal at ``beam_height`` and start at the rover centre.

On terrain (``env.mujoco.terrain.lidar``) the beams start ``beam_height`` above the ground under the
rover instead (``heights``): ``ground_relative`` casts them in the flat mirror scene (``World.lidar_view``),
``mast_plane`` in the terrain scene with the ground in the obstacle channel (``ground_hits``).
"""

from __future__ import annotations

from mjswarm.gl import select_gl_backend

select_gl_backend(strict=False)  # before mujoco is first imported: it binds its GL backend then

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from mjswarm.sensing.lidar import beam_directions  # noqa: E402
from mjswarm.sensing.scene_index import GROUND, ROCK, ROVER, TARGET, WALL, SceneIndex  # noqa: E402


def _groups(*groups: int) -> np.ndarray:
    mask = np.zeros(6, dtype=np.uint8)
    mask[list(groups)] = 1
    return mask


CHANNEL_GROUPS = (_groups(ROVER), _groups(TARGET), _groups(ROCK, WALL))
"""Geom groups cast against for the agents, targets and obstacles channels."""
MAST_PLANE_GROUPS = (_groups(ROVER), _groups(TARGET), _groups(ROCK, WALL, GROUND))
"""The same with the ground in the obstacle channel: terrain rising through the beam plane reads as obstacle."""


class RayLidar:
    """Casts every rover's beams in one scene; distances are ``inf`` where nothing is hit."""

    def __init__(self, num_beams: int, max_range: float, beam_height: float, ground_hits: bool = False) -> None:
        self.num_beams = num_beams
        self.max_range = float(max_range)
        self.beam_height = float(beam_height)
        self.channel_groups = MAST_PLANE_GROUPS if ground_hits else CHANNEL_GROUPS
        dirs = beam_directions(num_beams)
        self._vec = np.zeros((num_beams, 3))
        self._vec[:, :2] = dirs
        self._vec = self._vec.ravel()

    def scan(self, model: mujoco.MjModel, data: mujoco.MjData, index: SceneIndex, positions: np.ndarray,
             ground: np.ndarray | None = None) -> np.ndarray:
        """[N, 3, B] hit distances from each rover centre (kinematics must be up to date); beams at
        ``beam_height`` above z = 0, or above ``ground`` [N] (the height under each rover).

        Thread-safe for distinct scenes: the buffers are per call."""
        n = len(positions)
        dist = np.empty((n, 3, self.num_beams))
        geomid = np.empty((n, 3, self.num_beams), dtype=np.int32)
        pnt = np.array([0.0, 0.0, self.beam_height])
        bodies = index.rovers.bodies.tolist()
        for i in range(n):
            pnt[:2] = positions[i]
            if ground is not None:
                pnt[2] = self.beam_height + ground[i]
            for c, groups in enumerate(self.channel_groups):
                # flg_static=1: rocks, walls and markers live on the world body. Rows of the
                # C-contiguous buffers are written in place.
                mujoco.mj_multiRay(model, data, pnt, self._vec, groups, 1, bodies[i], geomid[i, c], dist[i, c], None,
                                   self.num_beams, self.max_range)
        return np.where(geomid >= 0, dist, np.inf)
