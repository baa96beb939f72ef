"""A chunk of physics steps of many worlds in one compiled, GIL-free loop: ``mujoco.rollout``'s loop, per world.

Each world of a batch made its own ``mujoco.rollout`` call per chunk, and the guidance step stacked what they
returned; here numba runs the same loop over every world of the batch at once on the worlds' MjModel / MjData
addresses (``mjswarm/native_mujoco.py``), world after world as the threads of a ``NativeTeam`` claim them. Per
world: clear the warning counters; per step, stop stepping once a warning fired (the remaining rows repeat the
current state, as a rollout's do), else ``mj_step``; record the state (``mjSTATE_FULLPHYSICS``) and the sensor
data. The controls stay where the controller left them in ``mjData.ctrl``, which is what a rollout given them
would set, so the trajectory is ``mj_step``'s bit for bit (``tests/test_mujoco_physics.py``).
"""

from __future__ import annotations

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

HANDLES = 4
"""Per world: MjModel address, MjData address, of its ``warning`` array and of its ``sensordata``."""


def handles(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """[HANDLES] int64: the addresses ``step_worlds`` works on (valid for the data's lifetime: MjData never
    moves its buffers)."""
    return np.array([model._address, data._address, data.warning.lastinfo.ctypes.data,
                     data.sensordata.ctypes.data], dtype=np.int64)


@numba.njit(cache=True, nogil=True)
def step_worlds(counters: np.ndarray, me: int, worlds: np.ndarray, nstep: int, nsensordata: int, states: np.ndarray,
                sensors: np.ndarray, warned: np.ndarray) -> None:
    """``nstep`` physics steps of each world of ``worlds`` [W, HANDLES] at its current controls, the worlds taken
    by the team's threads (``NativeTeam.run``: ``counters``, ``me``): states [W, nstep + 1, nstate] (row 0: the
    state before the first step), sensors [W, nstep, nsensordata] after each step, warned [W, NWARNING] which
    warnings fired."""
    while True:  # numba compiles no assignment expression
        w = next_item(counters, me, worlds.shape[0])
        if w < 0:
            break
        m, d = worlds[w, 0], worlds[w, 1]
        warning = numba.carray(i32_at(worlds[w, 2]), (2 * NWARNING,))  # mjWarningStat: lastinfo, number
        sensordata = numba.carray(f64_at(worlds[w, 3]), (nsensordata,))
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


@numba.njit(cache=True, nogil=True)
def kinematics_worlds(worlds: np.ndarray) -> None:
    """``mj_kinematics`` of each world of ``worlds`` [W, HANDLES]."""
    for w in range(worlds.shape[0]):
        mj_kinematics(worlds[w, 0], worlds[w, 1])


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
