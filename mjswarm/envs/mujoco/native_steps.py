"""A chunk of physics steps of many worlds in one compiled, GIL-free loop: ``mujoco.rollout``'s loop, per world,
with what the guidance step needs around it.

Each world of a batch made its own ``mujoco.rollout`` call per chunk, and the guidance step stacked what they
returned; here numba runs the same loop over every world of the batch at once on the worlds' MjModel / MjData
addresses (``mjswarm/native_mujoco.py``), world after world as the threads of a ``NativeTeam`` claim them
(``next_item``). Per world: clear the warning counters; per step, stop stepping once a warning fired (the remaining
rows repeat the current state, as a rollout's do), else ``mj_step``; record the state (``mjSTATE_FULLPHYSICS``) and
the sensor data. The controls are written into ``mjData.ctrl`` first, and stay there for the chunk, which is what a
rollout given them would set, so the trajectory is ``mj_step``'s bit for bit (``tests/test_mujoco_physics.py``).

The same thread also screens the world's states for faults and, after the guidance step's last chunk, computes
its end-state kinematics and screens that: per-world work that used to run on the caller's thread between the
calls, where no second physics thread could share it.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numba
import numpy as np

from mjswarm.native_mujoco import (
    NWARNING,
    f64_at,
    i32_at,
    mj_geom_distance,
    mj_get_state,
    mj_kinematics,
    mj_set_state,
    mj_step,
)
from mjswarm.native_team import next_item

STATE = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
"""What each step's recorded state holds: time, qpos, qvel, act, plugin state."""

HANDLES = 12
"""Per world, the addresses the compiled loops work on: MjModel, MjData, and of the data's ``warning``,
``sensordata``, ``ctrl``, ``qpos``, ``qvel``, ``xpos``, ``xmat`` and ``act`` arrays, of the world's rover homes
(``RoverJoints.home``, [N, 3] float64: each world's own, its layout's starts on flat ground) and of its terrain
heights (0: flat ground)."""
MODEL, DATA, WARNING, SENSORDATA, CTRL, QPOS, QVEL, XPOS, XMAT, ACT, HOME, HEIGHTS = range(HANDLES)


def handles(model: mujoco.MjModel, data: mujoco.MjData, home: np.ndarray, heights: np.ndarray | None = None
            ) -> np.ndarray:
    """[HANDLES] int64: the addresses ``step_worlds`` works on (valid for the data's lifetime: MjData never moves
    its buffers; ``home`` [N, 3] and ``heights`` [rows, cols], float64 and C-contiguous, must outlive them too)."""
    if home.dtype != np.float64 or not home.flags.c_contiguous:
        raise ValueError("the rover homes must be a C-contiguous float64 array")
    arrays = (data.warning.lastinfo, data.sensordata, data.ctrl, data.qpos, data.qvel, data.xpos, data.xmat, data.act,
              home)
    return np.array([model._address, data._address, *(a.ctypes.data for a in arrays),
                     0 if heights is None else heights.ctypes.data], dtype=np.int64)


class Screen(NamedTuple):
    """What the health screens of ``step_worlds`` know of one batch's rovers and world (the same for every world of
    an environment): the per-step fault screen (``screen_faults``) and the end-state screen (``_finish_world``)."""

    qpos: np.ndarray
    """[N] int64: each rover's first qpos address."""
    dof: np.ndarray
    """[N] int64: each rover's first dof address."""
    bodies: np.ndarray
    """[N] int64: each rover's body."""
    nq: int
    nv: int
    free: bool
    """Free-joint rovers (qpos is the world position); else slide joints."""
    z_from: int
    """0: no height to check, 1: a free joint's z, 2: a vertical slide joint's z above its home."""
    runaway: float
    on_map: bool
    """Rover centres must stay inside [0, width] x [0, height]."""
    width: float
    height: float
    rows: int
    """The terrain heights' shape (0, 0 on flat ground) and spacing in metres."""
    cols: int
    dx: float
    dy: float


@numba.njit(cache=True, nogil=True)
def step_worlds(counters: np.ndarray, me: int, worlds: np.ndarray, nstep: int, nsensordata: int,
                ctrl_index: np.ndarray, ctrl: np.ndarray, screen: Screen, finish: bool, states: np.ndarray,
                sensors: np.ndarray, warned: np.ndarray, flagged: np.ndarray, positions: np.ndarray,
                suspect: np.ndarray) -> None:
    """``nstep`` physics steps of each world of ``worlds`` [W, HANDLES], the worlds taken by the team's threads
    (``NativeTeam.run``: ``counters``, ``me``). Per world: first ``ctrl[w]`` [K] into its controls at
    ``ctrl_index`` [K] (K = 0: the controls stay), then the steps: states [W, nstep + 1, nstate] (row 0: the state
    before the first step), sensors [W, nstep, nsensordata] after each step, warned [W, NWARNING] which warnings
    fired; flagged [W] the fault screen of the steps' states (``screen_faults``). With ``finish`` (the guidance
    step's last chunk) also the end state's kinematics and ``_finish_world``: positions [W, N, 2], suspect [W]."""
    while True:  # numba compiles no assignment expression
        w = next_item(counters, me, worlds.shape[0])
        if w < 0:
            break
        m, d = worlds[w, MODEL], worlds[w, DATA]
        warning = numba.carray(i32_at(worlds[w, WARNING]), (2 * NWARNING,))  # mjWarningStat: lastinfo, number
        sensordata = numba.carray(f64_at(worlds[w, SENSORDATA]), (nsensordata,))
        controls = f64_at(worlds[w, CTRL])
        for k in range(ctrl_index.shape[0]):
            controls[ctrl_index[k]] = ctrl[w, k]
        for i in range(NWARNING):
            warning[2 * i + 1] = 0
        mj_get_state(m, d, states[w, 0].ctypes, STATE)
        stopped = False
        for t in range(nstep):
            if not stopped:
                for i in range(NWARNING):
                    if warning[2 * i + 1]:
                        stopped = True
            if not stopped:
                mj_step(m, d)
            mj_get_state(m, d, states[w, t + 1].ctypes, STATE)
            sensors[w, t, :] = sensordata
        for i in range(NWARNING):
            warned[w, i] = warning[2 * i + 1] > 0
        flagged[w] = _screen_world(states[w], screen, worlds[w])
        if finish:
            suspect[w] = _finish_world(worlds[w], screen, positions[w])


@numba.njit(cache=True, nogil=True)
def finish_worlds(worlds: np.ndarray, screen: Screen, positions: np.ndarray, suspect: np.ndarray) -> None:
    """``_finish_world`` of each world of ``worlds`` [W, HANDLES] (those whose steps stopped before the guidance
    step's last chunk): positions [W, N, 2], suspect [W]."""
    for w in range(worlds.shape[0]):
        suspect[w] = _finish_world(worlds[w], screen, positions[w])


@numba.njit(cache=True, nogil=True)
def _finish_world(world: np.ndarray, screen: Screen, positions: np.ndarray) -> bool:
    """The end of one world's guidance step: ``mj_kinematics`` (rays and positions read the end state), the rover
    centres into positions [N, 2], and whether ``World._health`` must look at the end state: a non-finite position
    or velocity, a rover over the runaway speed, or a body axis tipped past 60 degrees."""
    mj_kinematics(world[MODEL], world[DATA])
    qpos, qvel = f64_at(world[QPOS]), f64_at(world[QVEL])
    xpos, xmat = f64_at(world[XPOS]), f64_at(world[XMAT])
    suspect = False
    for k in range(screen.nq):
        if not np.isfinite(qpos[k]):
            suspect = True
    for k in range(screen.nv):
        if not np.isfinite(qvel[k]):
            suspect = True
    for i in range(screen.bodies.shape[0]):
        b, v = screen.bodies[i], screen.dof[i]
        positions[i, 0], positions[i, 1] = xpos[3 * b], xpos[3 * b + 1]
        if np.hypot(qvel[v], qvel[v + 1]) > screen.runaway or xmat[9 * b + 8] < 0.5:
            suspect = True
    return suspect


@numba.njit(cache=True, nogil=True)
def screen_faults(states: np.ndarray, screen: Screen, worlds: np.ndarray) -> np.ndarray:
    """[A] bool: which worlds ``World._fault`` must look at, from their states [A, T + 1, nstate] from row 1 (what
    ``step_worlds`` runs per world; ``worlds`` [A, HANDLES])."""
    out = np.zeros(states.shape[0], dtype=np.bool_)
    for a in range(states.shape[0]):
        out[a] = _screen_world(states[a], screen, worlds[a])
    return out


SURFACE_MARGIN = 1e-6
"""Metres above its surface within which the screen hands a rover on terrain to the exact check (``World._fault``,
NumPy's ``surface_height``), whatever rounding the compiled interpolation differs by."""


@numba.njit(cache=True, nogil=True)
def _screen_world(states: np.ndarray, screen: Screen, world: np.ndarray) -> bool:
    """A superset of the faulty steps among one world's states [T + 1, nstate] from row 1 (``RoverJoints.poses_in``'s
    poses, by the world's own rover homes; ``world`` its handles): a non-finite value, a rover over the runaway
    speed, off the map, under z = 0 or, on terrain (its heights, [rows, cols]), within ``SURFACE_MARGIN`` of its
    surface or under it."""
    terrain = screen.rows > 0
    grid = numba.carray(f64_at(world[HEIGHTS]), (screen.rows, screen.cols)) if terrain else np.zeros((0, 0))
    home = numba.carray(f64_at(world[HOME]), (screen.qpos.shape[0], 3))
    nq, z_from = screen.nq, screen.z_from
    for t in range(1, states.shape[0]):
        row = states[t]
        for k in range(row.shape[0]):
            if not np.isfinite(row[k]):
                return True
        for i in range(screen.qpos.shape[0]):
            q, v = 1 + screen.qpos[i], 1 + nq + screen.dof[i]
            x, y = row[q], row[q + 1]
            if not screen.free:
                x, y = x + home[i, 0], y + home[i, 1]
            if np.hypot(row[v], row[v + 1]) > screen.runaway:
                return True
            if screen.on_map and (x < 0 or x > screen.width or y < 0 or y > screen.height):
                return True
            if z_from == 0:
                continue
            z = row[q + 2] if z_from == 1 else row[q + 2] + home[i, 2]
            if terrain:
                if z - _surface(grid, screen.dx, screen.dy, x, y) < SURFACE_MARGIN:
                    return True
            elif z < 0.0:
                return True
    return False


@numba.njit(cache=True, nogil=True)
def _surface(heights: np.ndarray, dx: float, dy: float, x: float, y: float) -> float:
    """``terrain.surface_height`` at one point (x, y finite)."""
    rows, cols = heights.shape
    fx = min(max(x / dx, 0.0), float(cols - 1))
    fy = min(max(y / dy, 0.0), float(rows - 1))
    c = int(min(max(fx, 0.0), float(cols - 2)))
    r = int(min(max(fy, 0.0), float(rows - 2)))
    u, v = fx - c, fy - r
    z00, z01, z10, z11 = heights[r, c], heights[r, c + 1], heights[r + 1, c], heights[r + 1, c + 1]
    if u >= v:
        return z00 + u * (z01 - z00) + v * (z11 - z01)
    return z00 + v * (z10 - z00) + u * (z11 - z10)


@numba.njit(cache=True, nogil=True)
def rover_poses(worlds: np.ndarray, bodies: np.ndarray, act_index: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What the go-to-goal controller reads of each world of ``worlds`` [W, HANDLES]: rover centres [W, N, 2], the
    x axis of each body frame in the plane [W, N, 2] (xmat entries 0 and 3: the heading is their arctan2) and the
    activations at ``act_index`` [N, K] ([W, N, K]; K = 0 for servos without activations)."""
    w, n, k = worlds.shape[0], bodies.shape[0], act_index.shape[1]
    pos, axis, act = np.empty((w, n, 2)), np.empty((w, n, 2)), np.empty((w, n, k))
    for a in range(w):
        xpos, xmat, acts = f64_at(worlds[a, XPOS]), f64_at(worlds[a, XMAT]), f64_at(worlds[a, ACT])
        for i in range(n):
            b = bodies[i]
            pos[a, i, 0], pos[a, i, 1] = xpos[3 * b], xpos[3 * b + 1]
            axis[a, i, 0], axis[a, i, 1] = xmat[9 * b], xmat[9 * b + 3]
            for j in range(k):
                act[a, i, j] = acts[act_index[i, j]]
    return pos, axis, act


@numba.njit(cache=True, nogil=True)
def add_touching_pairs(worlds: np.ndarray, states: np.ndarray, touching: np.ndarray, shells: np.ndarray,
                       pairs: np.ndarray) -> None:
    """Add to pairs [W, N, N] (i < j) the rover pairs whose shells touched at any step of each world of
    ``worlds`` [W, 2] (MjModel address, a scratch MjData's address): touching [W, T, N] which rovers touched
    another rover at step t, states [W, T, nstate] the states the steps started from (what the sensors saw).

    At a step where exactly two rovers touched another they touched each other; where three or more did, MuJoCo's
    signed geom distance between their shells (``shells`` [N] geom ids) in that state sorts out which of them
    touched, for the pairs not found yet (a step whose every pair is found already is not posed)."""
    n = touching.shape[2]
    for w in range(worlds.shape[0]):
        m, d = worlds[w, 0], worlds[w, 1]
        for t in range(touching.shape[1]):
            count, first, second, unknown = 0, -1, -1, False
            for i in range(n):
                if touching[w, t, i]:
                    count += 1
                    if first < 0:
                        first = i
                    elif second < 0:
                        second = i
            if count == 2:
                pairs[w, first, second] = True
                continue
            if count < 2:
                continue
            for i in range(n):
                for j in range(i + 1, n):
                    if touching[w, t, i] and touching[w, t, j] and not pairs[w, i, j]:
                        unknown = True
            if not unknown:
                continue
            mj_set_state(m, d, states[w, t].ctypes, STATE)
            mj_kinematics(m, d)
            for i in range(n):
                for j in range(i + 1, n):
                    if (touching[w, t, i] and touching[w, t, j] and not pairs[w, i, j]
                            and mj_geom_distance(m, d, shells[i], shells[j], 0.0, 0) < 0):
                        pairs[w, i, j] = True
