"""``mj_multiRay`` called from compiled loops: every beam of every rover of many worlds in one GIL-free call.

Called from Python, each of a step's 3 x N casts per world paid the binding's argument conversion and the
interpreter around it (~10 us, a third of a cast); here numba calls MuJoCo's own ``mj_multiRay`` (the C symbol of
the ``libmujoco`` the ``mujoco`` package loaded) on the addresses of the channels' models and data, so the distances
are MuJoCo's, hit for hit, and a batch's LIDAR is one native loop that the physics threads run together (``nogil``,
``mjswarm.native_team``: the worlds claimed by ``next_item``). What each world's casts need first runs in the same
loop, on the thread that casts it: posing the rover channel's mocap shells from the scene (``POSE``) and the rover-
channel cull (``RayChannel.cull``, ``CULL``).
"""

from __future__ import annotations

import numba
import numpy as np

from mjswarm.native_mujoco import f64_at, i32_at, mj_kinematics, mj_multi_ray
from mjswarm.native_team import next_item

POSE = 9
"""A world's pose row (int64): its scene data's ``xpos`` and ``xquat`` addresses and body count, the rover
channel's MjModel and MjData addresses, that data's ``mocap_pos`` and ``mocap_quat`` addresses, the address of
the int32 scene body of each rover's shell, the rover count; all 0: nothing to pose."""
CULL = 5
"""A channel's cull row (int64): its data's ``geom_xpos``, its model's ``geom_rbound``, ``geom_group`` and
``geom_bodyid`` addresses, its geom count; a count of 0: no cull."""


@numba.njit(cache=True, nogil=True)
def cast_worlds(counters: np.ndarray, me: int, models: np.ndarray, datas: np.ndarray, groups: np.ndarray,
                excludes: np.ndarray, culls: np.ndarray, poses: np.ndarray, origins: np.ndarray, vec: np.ndarray,
                cutoff: float, channels: np.ndarray, geomid: np.ndarray, dist: np.ndarray) -> None:
    """For world w and each channel c of ``channels`` (the rover channel, 0, first posed by poses[w], ``POSE``):
    for rover i ``mj_multiRay`` on (models[w, c], datas[w, c]) from origins[w, i] along every direction of ``vec``
    [B * 3], against geom groups groups[c] [6], static geoms included and body excludes[w, c, i] skipped (-1:
    none), up to ``cutoff``, into geomid / dist [W, N, C, B] (the other channels' rows left as they are). A channel
    with a cull row (culls[w, c], ``CULL``) skips the casts of rovers none
    of whose geoms is in range (geomid -1). The worlds are taken by the team's threads (``NativeTeam.run``:
    ``counters``, ``me``); one world's casts share its MjData's stack, so they stay on one thread."""
    nbeam = vec.shape[0] // 3
    n = origins.shape[1]
    while True:  # numba compiles no assignment expression
        w = next_item(counters, me, origins.shape[0])
        if w < 0:
            break
        for c in channels:
            if c == 0 and poses[w, 8]:
                _pose_shells(poses[w])
            ng = culls[w, c, 4]
            keep = np.ones(n, dtype=np.bool_)
            if ng:
                keep = any_in_range(origins[w], numba.carray(f64_at(culls[w, c, 0]), (ng, 3)),
                                    numba.carray(f64_at(culls[w, c, 1]), (ng,)),
                                    numba.carray(i32_at(culls[w, c, 2]), (ng,)),
                                    numba.carray(i32_at(culls[w, c, 3]), (ng,)), groups[c], excludes[w, c], cutoff)
            for i in range(n):
                if not keep[i]:
                    geomid[w, i, c, :] = -1
                    continue
                mj_multi_ray(models[w, c], datas[w, c], origins[w, i].ctypes, vec.ctypes, groups[c].ctypes, 1,
                             excludes[w, c, i], geomid[w, i, c].ctypes, dist[w, i, c].ctypes, 0, nbeam, cutoff)


@numba.njit(cache=True, nogil=True)
def _pose_shells(row: np.ndarray) -> None:
    """Put the rover channel's mocap shells where the scene's rover bodies are (a ``POSE`` row), then its
    kinematics."""
    nbody, n = row[2], row[8]
    xpos, xquat = numba.carray(f64_at(row[0]), (nbody, 3)), numba.carray(f64_at(row[1]), (nbody, 4))
    mocap_pos, mocap_quat = numba.carray(f64_at(row[5]), (n, 3)), numba.carray(f64_at(row[6]), (n, 4))
    bodies = numba.carray(i32_at(row[7]), (n,))
    for i in range(n):
        mocap_pos[i, :] = xpos[bodies[i]]
        mocap_quat[i, :] = xquat[bodies[i]]
    mj_kinematics(row[3], row[4])


@numba.njit(cache=True, nogil=True)
def any_in_range(positions: np.ndarray, xpos: np.ndarray, rbound: np.ndarray, geom_group: np.ndarray,
                 bodyid: np.ndarray, groups: np.ndarray, exclude: np.ndarray, max_range: float) -> np.ndarray:
    """[N] bool: some geom of ``groups`` not on rover i's excluded body has its centre within planar distance
    ``max_range`` + its bounding radius (+ 1e-6) of positions[i] (x, y; further columns ignored): the test by
    which ``mj_multiRay`` would keep it (planar <= 3-D distance), so a rover with none reads nothing in that
    channel."""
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
