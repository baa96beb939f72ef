"""The guidance step of a batch of worlds: one native call per chunk of physics steps, the rest over batch arrays.

A guidance step runs in chunks (the slide rover: one chunk, its servos hold the setpoint; diffdrive: one per
control period). Each chunk of every world still going is one compiled call (``run_chunk``:
``native_steps.step_worlds``, ``mujoco.rollout``'s loop over all the worlds, which leaves each MjData, warm start
included, where ``mj_step`` would) that writes every step's state and sensors into [W, ...] arrays. Everything
between the calls runs once over those arrays instead of once per world: the health screen of every physics
step's state (an exact per-world check only where the screen flags one), the obstacle-contact flags, which
worlds had touching rovers, and the go-to-goal controller's commands. Every operation is element-wise per
world, so each world's trajectory, flags and messages are the ones it gets stepped alone (``World.guide`` is this
function over one world). With physics threads (``env.mujoco.workers``) the Python stays on the calling thread
and each chunk's native loop runs on all of them (``mjswarm.native_team``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numba
import numpy as np

from mjswarm.envs.mujoco.native_steps import NWARNING, STATE, add_touching_pairs, kinematics_worlds, step_worlds
from mjswarm.native_mujoco import f64_at
from mjswarm.native_team import SERIAL, NativeTeam

if TYPE_CHECKING:
    from mjswarm.envs.mujoco.world import DataViews, World


@dataclass
class GuidanceReport:
    positions: np.ndarray
    """[N, 2] rover centres at the end of the step."""
    obstacle_contact: np.ndarray
    """[N] bool: the shell touched a rock or a wall during the step."""
    agent_contact: np.ndarray
    """[N] bool: the shell touched another rover during the step."""
    agent_pairs: int
    """Distinct rover pairs that touched during the step."""
    unstable: bool
    """The physics diverged (warnings, NaN or runaway speed)."""
    reason: str = ""


@dataclass
class GuidanceReports:
    """One guidance step of W worlds: ``GuidanceReport``'s fields stacked ([W, ...]; ``reasons`` a list)."""

    positions: np.ndarray
    obstacle_contact: np.ndarray
    agent_contact: np.ndarray
    agent_pairs: np.ndarray
    unstable: np.ndarray
    reasons: list[str]

    def __getitem__(self, i: int) -> GuidanceReport:
        return GuidanceReport(self.positions[i], self.obstacle_contact[i], self.agent_contact[i],
                              int(self.agent_pairs[i]), bool(self.unstable[i]), self.reasons[i])


def guide_worlds(worlds: Sequence[World], setpoints: np.ndarray, team: NativeTeam = SERIAL) -> GuidanceReports:
    """Drive every world's rovers towards its ``setpoints`` [E, N, 2] for one guidance period. The worlds share a
    rover model, swarm size and settings (one environment's worlds); their layouts may differ. The physics steps
    of each chunk are shared out world by world among the ``team``'s threads (physics threads)."""
    first = worlds[0]
    cfg, index = first.cfg, first.index
    e, n_rovers = len(worlds), len(index.rovers.bodies)
    for world, goal in zip(worlds, setpoints, strict=True):
        world.aim(goal)
    updates = first.controller.needs_updates
    if updates:
        update_controllers(worlds)
    obstacle = np.zeros((e, n_rovers), dtype=bool)
    pairs = np.zeros((e, n_rovers, n_rovers), dtype=bool)  # [i, j], i < j: rovers i and j touched
    warned = np.zeros((e, NWARNING), dtype=bool)
    faults = [""] * e
    handles = np.stack([w.handles for w in worlds])
    going = np.arange(e)
    done = 0
    while done < cfg.substeps and going.size:
        n = min(first._chunk, cfg.substeps - done)
        active = [worlds[i] for i in going]
        sensors, states, chunk_warned = run_chunk(active, handles[going], n, team)
        for a in np.flatnonzero(_may_be_faulty(active, states)):
            faults[going[a]] = active[a]._fault(states[a, 1:])
        obstacle[going] |= (sensors[..., index.obstacle_sensors] > 0).any(axis=1)
        # a shell's contacts minus its obstacle contacts are contacts with other shells
        rover = sensors[..., index.shell_sensors] > sensors[..., index.obstacle_sensors]  # [A, n, N]
        touch = np.flatnonzero(rover.any(axis=(1, 2)))
        if touch.size:
            found = pairs[going[touch]]
            add_touching_pairs(np.stack([active[a].pair_handles for a in touch]), states[touch, :n], rover[touch],
                               index.rovers.shells, found)
            pairs[going[touch]] = found
        warned[going] |= chunk_warned  # counted from zero at each chunk's start
        done += n
        if updates:
            update_controllers(active)
        stopped = warned[going].any(axis=1) | np.array([bool(faults[i]) for i in going])
        going = going[~stopped]
    kinematics_worlds(handles)  # rays and positions read the end state
    views = [w.views for w in worlds]
    unhealthy = warned.any(axis=1) | _may_be_unhealthy(first, views)
    reasons = faults
    for i in np.flatnonzero(unhealthy):
        if not faults[i]:
            reasons[i] = worlds[i]._health(warned[i])[1]
    positions = np.stack([v.xpos for v in views])[:, index.rovers.bodies, :2]  # RoverJoints.positions
    agent_contact = pairs.any(axis=2) | pairs.any(axis=1)
    return GuidanceReports(positions, obstacle, agent_contact, pairs.sum(axis=(1, 2)),
                           np.array([bool(r) for r in reasons]), reasons)


def run_chunk(worlds: Sequence[World], handles: np.ndarray, nstep: int, team: NativeTeam = SERIAL
              ) -> tuple[np.ndarray, ...]:
    """``nstep`` physics steps of ``worlds`` (their ``handles`` [W, 4]) at their current controls, in one native
    loop that the ``team``'s threads run together: (sensors [W, nstep, nsensordata] after each step, states [W,
    nstep + 1, nstate] with row 0 the chunk's start, warned [W, NWARNING] which MuJoCo warnings fired; a world
    stops stepping at its first warning)."""
    m = worlds[0].model
    w = len(worlds)
    states = np.empty((w, nstep + 1, mujoco.mj_stateSize(m, STATE)))
    sensors = np.empty((w, nstep, m.nsensordata))
    warned = np.empty((w, NWARNING), dtype=bool)
    team.run(step_worlds, handles, nstep, m.nsensordata, states, sensors, warned)
    return sensors, states, warned


def _may_be_faulty(worlds: Sequence[World], states: np.ndarray) -> np.ndarray:
    """[A] bool: which of ``worlds`` ``World._fault`` must look at, from their states after each physics step
    (``run_chunk``'s states [A, T + 1, nstate] from row 1). A superset of the faulty ones: a non-finite value, a
    rover over the runaway speed, off the map, under z = 0 or, on terrain, within ``SURFACE_MARGIN`` of its own
    world's surface or under it."""
    world = worlds[0]
    rovers = world.index.rovers
    z_from = 1 if rovers.free else 2 if rovers.vertical else 0
    w, h = world.map_size if world.map_size is not None else (np.inf, np.inf)
    if world.terrain is None:
        grids, rows, cols, dx, dy = np.zeros(0, dtype=np.int64), 0, 0, 1.0, 1.0
    else:
        # each world stands on its own heightfield (same shape and spacing: one map size)
        grids = np.array([wd.terrain.heights.ctypes.data for wd in worlds], dtype=np.int64)
        (rows, cols), (dx, dy) = world.terrain.heights.shape, world.terrain.spacing
    return _screen(states, rovers.qpos, rovers.dof, world.model.nq, rovers.free, rovers.home, z_from,
                   world.cfg.runaway_speed, world.map_size is not None, float(w), float(h), grids, rows, cols,
                   float(dx), float(dy))


SURFACE_MARGIN = 1e-6
"""Metres above its surface within which the screen hands a rover on terrain to the exact check (``World._fault``,
NumPy's ``surface_height``), whatever rounding the compiled interpolation differs by."""


@numba.njit(cache=True, nogil=True)
def _screen(states: np.ndarray, qpos: np.ndarray, dof: np.ndarray, nq: int, free: bool, home: np.ndarray,
            z_from: int, runaway: float, on_map: bool, w: float, h: float, grids: np.ndarray, rows: int, cols: int,
            dx: float, dy: float) -> np.ndarray:
    """``_may_be_faulty`` in one pass over the states from row 1 (``RoverJoints.poses_in``'s poses): z_from 0:
    no height, 1: a free joint's z, 2: a vertical slide joint's z above its home; ``grids`` [A]: the address of
    each world's heights [rows, cols] (float64), samples dx, dy apart, or none on flat ground (z compared with 0)."""
    out = np.zeros(states.shape[0], dtype=np.bool_)
    flat = np.zeros((0, 0))  # flat ground: no grid, allocated once
    for a in range(states.shape[0]):
        heights = numba.carray(f64_at(grids[a]), (rows, cols)) if grids.shape[0] else flat
        for t in range(1, states.shape[1]):
            row = states[a, t]
            for k in range(row.shape[0]):
                if not np.isfinite(row[k]):
                    out[a] = True
            if out[a]:
                break
            for i in range(qpos.shape[0]):
                q, v = 1 + qpos[i], 1 + nq + dof[i]
                x, y = row[q], row[q + 1]
                if not free:
                    x, y = x + home[i, 0], y + home[i, 1]
                if np.hypot(row[v], row[v + 1]) > runaway:
                    out[a] = True
                if on_map and (x < 0 or x > w or y < 0 or y > h):
                    out[a] = True
                if z_from == 0:
                    continue
                z = row[q + 2] if z_from == 1 else row[q + 2] + home[i, 2]
                ground = 0.0 if grids.shape[0] == 0 else _surface(heights, dx, dy, x, y)
                if z - ground < (0.0 if grids.shape[0] == 0 else SURFACE_MARGIN):
                    out[a] = True
    return out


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


def _may_be_unhealthy(world: World, views: Sequence[DataViews]) -> np.ndarray:
    """[E] bool: which worlds' end state ``World._health`` must look at (besides those with warnings): a
    non-finite position or velocity, a rover over the runaway speed, or a body axis tipped past 60 degrees."""
    rovers = world.index.rovers
    qpos, qvel = np.stack([v.qpos for v in views]), np.stack([v.qvel for v in views])
    suspect = ~(np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1))
    speed = np.hypot(qvel[:, rovers.dof], qvel[:, rovers.dof + 1])  # RoverJoints.planar_speed
    suspect |= (speed > world.cfg.runaway_speed).any(axis=1)
    upright = np.stack([v.xmat for v in views])[:, rovers.bodies, 8]
    return suspect | (upright < 0.5).any(axis=1)


def update_controllers(worlds: Sequence[World]) -> None:
    """The go-to-goal commands of every world from its current poses, in one element-wise pass."""
    ctl = worlds[0].controller
    bodies = worlds[0].index.rovers.bodies
    datas = [w.data for w in worlds]
    pos = np.stack([d.xpos[bodies, :2] for d in datas])
    mat = np.stack([d.xmat[bodies] for d in datas])
    yaw = np.arctan2(mat[..., 3], mat[..., 0])  # RoverJoints.headings
    act = np.stack([d.act[ctl.act] for d in datas]) if ctl.ramped else None
    goal = np.stack([w.controller.goal for w in worlds])
    for d, command in zip(datas, ctl.commands(pos, yaw, goal, act), strict=True):
        d.ctrl[ctl.actuators] = command
