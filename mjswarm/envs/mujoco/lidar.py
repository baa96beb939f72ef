"""LIDAR through ``mj_multiRay``: per-channel nearest hits, the kinematic backend's semantics.

Each channel is one multi-ray call restricted by geom group: rover shells (own body excluded),
target markers still uncollected (collected ones move to the never-sensed group), and rocks
plus walls. Beams are horizontal at ``beam_height`` and start at the rover centre.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjswarm.envs.mujoco.scene import ROCK, ROVER, TARGET, WALL, SceneIndex
from mjswarm.sensing.lidar import beam_directions


def _groups(*groups: int) -> np.ndarray:
    mask = np.zeros(6, dtype=np.uint8)
    mask[list(groups)] = 1
    return mask


CHANNEL_GROUPS = (_groups(ROVER), _groups(TARGET), _groups(ROCK, WALL))
"""Geom groups cast against for the agents, targets and obstacles channels."""


class RayLidar:
    """Casts every rover's beams in one scene; distances are ``inf`` where nothing is hit."""

    def __init__(self, num_beams: int, max_range: float, beam_height: float) -> None:
        self.num_beams = num_beams
        self.max_range = float(max_range)
        self.beam_height = float(beam_height)
        dirs = beam_directions(num_beams)
        self._vec = np.zeros((num_beams, 3))
        self._vec[:, :2] = dirs
        self._vec = self._vec.ravel()

    def scan(self, model: mujoco.MjModel, data: mujoco.MjData, index: SceneIndex, positions: np.ndarray) -> np.ndarray:
        """[N, 3, B] hit distances from each rover centre (kinematics must be up to date).

        Thread-safe for distinct scenes: the buffers are per call."""
        n = len(positions)
        dist = np.empty((n, 3, self.num_beams))
        geomid = np.empty((n, 3, self.num_beams), dtype=np.int32)
        pnt = np.array([0.0, 0.0, self.beam_height])
        bodies = index.rovers.bodies.tolist()
        for i in range(n):
            pnt[:2] = positions[i]
            for c, groups in enumerate(CHANNEL_GROUPS):
                # flg_static=1: rocks, walls and markers live on the world body. Rows of the
                # C-contiguous buffers are written in place.
                mujoco.mj_multiRay(model, data, pnt, self._vec, groups, 1, bodies[i], geomid[i, c], dist[i, c], None,
                                   self.num_beams, self.max_range)
        return np.where(geomid >= 0, dist, np.inf)
