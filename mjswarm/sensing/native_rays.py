"""``mj_multiRay`` called from compiled loops: every beam of every rover of many worlds in one GIL-free call.

Called from Python, each of a step's 3 x N casts per world paid the binding's argument conversion and the
interpreter around it (~10 us, a third of a cast); here numba calls MuJoCo's own ``mj_multiRay`` (the C symbol of
the ``libmujoco`` the ``mujoco`` package loaded) on the addresses of the channels' models and data, so the
distances are MuJoCo's, hit for hit, and a batch's LIDAR is one native loop that the physics threads run together
(``nogil``, ``mjswarm.native_team``). The rover-channel cull (``RayChannel.cull``) runs compiled too.
"""

from __future__ import annotations

import numba
import numpy as np

from mjswarm.native_mujoco import mj_multi_ray
from mjswarm.native_team import next_item


@numba.njit(cache=True, nogil=True)
def cast_worlds(counters: np.ndarray, me: int, models: np.ndarray, datas: np.ndarray, groups: np.ndarray,
                excludes: np.ndarray, skip: np.ndarray, origins: np.ndarray, vec: np.ndarray, cutoff: float,
                geomid: np.ndarray, dist: np.ndarray) -> None:
    """For world w, rover i and channel c, ``mj_multiRay`` on (models[w, c], datas[w, c]) from origins[w, i]
    along every direction of ``vec`` [B * 3], against geom groups groups[c] [6], static geoms included and
    body excludes[w, c, i] skipped (-1: none), up to ``cutoff``, into geomid / dist [W, N, C, B]; a skipped
    cast (skip[w, c, i]) reads nothing (geomid -1). The worlds are taken by the team's threads
    (``NativeTeam.run``: ``counters``, ``me``); one world's casts share its MjData's stack, so they stay on one
    thread."""
    nbeam = vec.shape[0] // 3
    while True:  # numba compiles no assignment expression
        w = next_item(counters, me, origins.shape[0])
        if w < 0:
            break
        for i in range(origins.shape[1]):
            for c in range(groups.shape[0]):
                if skip[w, c, i]:
                    geomid[w, i, c, :] = -1
                    continue
                mj_multi_ray(models[w, c], datas[w, c], origins[w, i].ctypes, vec.ctypes, groups[c].ctypes, 1,
                             excludes[w, c, i], geomid[w, i, c].ctypes, dist[w, i, c].ctypes, 0, nbeam, cutoff)


@numba.njit(cache=True, nogil=True)
def any_in_range(positions: np.ndarray, xpos: np.ndarray, rbound: np.ndarray, geom_group: np.ndarray,
                 bodyid: np.ndarray, groups: np.ndarray, exclude: np.ndarray, max_range: float) -> np.ndarray:
    """[N] bool: some geom of ``groups`` not on rover i's excluded body has its centre within planar distance
    ``max_range`` + its bounding radius (+ 1e-6) of positions[i]: the test by which ``mj_multiRay`` would keep it
    (planar <= 3-D distance), so a rover with none reads nothing in that channel."""
    n, g = positions.shape[0], xpos.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        for j in range(g):
            if not groups[min(max(geom_group[j], 0), groups.shape[0] - 1)] or bodyid[j] == exclude[i]:
                continue
            reach = max_range + rbound[j] + 1e-6
            dx, dy = positions[i, 0] - xpos[j, 0], positions[i, 1] - xpos[j, 1]
            if dx ** 2 + dy ** 2 <= reach ** 2:
                out[i] = True
                break
    return out
