"""The guidance step of a batch of worlds: one native rollout per world and chunk, the rest over stacked arrays.

A guidance step runs in chunks (the slide rover: one chunk, its servos hold the setpoint; diffdrive: one per
control period). Per chunk each world still makes its own ``mujoco.rollout`` call (``World._run``: the call
leaves that world's MjData, warm start included, where ``mj_step`` would). Everything between the calls runs
once over the stacked [E, ...] arrays of the worlds instead of once per world: the health screen of every
physics step's state (an exact per-world check only where the screen flags one), the obstacle-contact flags,
which worlds had touching rovers, and the go-to-goal controller's commands. Every operation is element-wise per
world, so each world's trajectory, flags and messages are the ones it gets stepped alone (``World.guide`` is this
function over one world), and physics threads each run it over a slice of the worlds
(``MujocoSwarmEnv._apply_guidance``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numba
import numpy as np

if TYPE_CHECKING:
    from mjswarm.envs.mujoco.world import World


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

def guide_worlds(worlds: Sequence[World], setpoints: np.ndarray) -> list[GuidanceReport]:
    """Drive every world's rovers towards its ``setpoints`` [E, N, 2] for one guidance period. The worlds share a
    rover model, swarm size and settings (one environment's worlds); their layouts may differ."""
    first = worlds[0]
    cfg, index = first.cfg, first.index
    e, n_rovers = len(worlds), len(index.rovers.bodies)
    for world, goal in zip(worlds, setpoints, strict=True):
        world.aim(goal)
    updates = first.controller.needs_updates
    if updates:
        update_controllers(worlds)
    obstacle = np.zeros((e, n_rovers), dtype=bool)
    touched: list[set[tuple[int, int]]] = [set() for _ in range(e)]
    warned = np.zeros((e, len(first.data.warning)), dtype=bool)
    faults = [""] * e
    going = np.arange(e)
    done = 0
    while done < cfg.substeps and going.size:
        n = min(first._chunk, cfg.substeps - done)
        active = [worlds[i] for i in going]
        for world in active:
            world._run(n)
        sensors = np.stack([w._sensors[0, :n] for w in active])  # [A, n, nsensordata]
        states = np.stack([w._states[0, :n + 1] for w in active])  # [A, n + 1, nstate]: row 0 the chunk's start
        for a in np.flatnonzero(_may_be_faulty(first, states[:, 1:])):
            faults[going[a]] = active[a]._fault(states[a, 1:])
        obstacle[going] |= (sensors[..., index.obstacle_sensors] > 0).any(axis=1)
        rover = sensors[..., index.shell_sensors] > sensors[..., index.obstacle_sensors]  # [A, n, N]
        for a in np.flatnonzero(rover.any(axis=(1, 2))):
            active[a]._add_rover_pairs(touched[going[a]], sensors[a], states[a, :n])
        warned[going] |= np.stack([w.views.warnings for w in active]) > 0  # a rollout clears them first
        done += n
        if updates:
            update_controllers(active)
        stopped = warned[going].any(axis=1) | np.array([bool(faults[i]) for i in going])
        going = going[~stopped]
    for world in worlds:
        mujoco.mj_kinematics(world.model, world.data)  # rays and positions read the end state
    unhealthy = warned.any(axis=1) | _may_be_unhealthy(worlds)
    reports = []
    for i, world in enumerate(worlds):
        agent_contact = np.zeros(n_rovers, dtype=bool)
        agent_contact[[r for pair in touched[i] for r in pair]] = True
        if faults[i]:
            unstable, reason = True, faults[i]
        else:
            unstable, reason = world._health(warned[i]) if unhealthy[i] else (False, "")
        reports.append(GuidanceReport(
            positions=world.positions(), obstacle_contact=obstacle[i], agent_contact=agent_contact,
            agent_pairs=len(touched[i]), unstable=unstable, reason=reason,
        ))
    return reports


def _may_be_faulty(world: World, states: np.ndarray) -> np.ndarray:
    """[A] bool: which worlds' states [A, T, nstate] ``World._fault`` must look at. A superset of the faulty ones:
    a non-finite value, a rover over the runaway speed, off the map or under z = 0; on terrain every world
    (the depth under each world's own heightfield is checked there)."""
    if world.terrain is not None:
        return np.ones(len(states), dtype=bool)
    rovers = world.index.rovers
    z_from = 1 if rovers.free else 2 if rovers.vertical else 0
    w, h = world.map_size if world.map_size is not None else (np.inf, np.inf)
    return _screen(np.ascontiguousarray(states), rovers.qpos, rovers.dof, world.model.nq, rovers.free, rovers.home,
                   z_from, world.cfg.runaway_speed, world.map_size is not None, float(w), float(h))


@numba.njit(cache=True)
def _screen(states: np.ndarray, qpos: np.ndarray, dof: np.ndarray, nq: int, free: bool, home: np.ndarray,
            z_from: int, runaway: float, on_map: bool, w: float, h: float) -> np.ndarray:
    """``_may_be_faulty`` in one pass over the states (``RoverJoints.poses_in``'s poses): z_from 0: no height,
    1: a free joint's z, 2: a vertical slide joint's z above its home."""
    out = np.zeros(states.shape[0], dtype=np.bool_)
    for a in range(states.shape[0]):
        for t in range(states.shape[1]):
            row = states[a, t]
            for k in range(row.shape[0]):
                if not np.isfinite(row[k]):
                    out[a] = True
            for i in range(qpos.shape[0]):
                q, v = 1 + qpos[i], 1 + nq + dof[i]
                x, y = row[q], row[q + 1]
                if not free:
                    x, y = x + home[i, 0], y + home[i, 1]
                if np.hypot(row[v], row[v + 1]) > runaway:
                    out[a] = True
                if on_map and (x < 0 or x > w or y < 0 or y > h):
                    out[a] = True
                if z_from == 1 and row[q + 2] < 0.0:
                    out[a] = True
                if z_from == 2 and row[q + 2] + home[i, 2] < 0.0:
                    out[a] = True
    return out


def _may_be_unhealthy(worlds: Sequence[World]) -> np.ndarray:
    """[E] bool: which worlds' end state ``World._health`` must look at (besides those with warnings): a
    non-finite position or velocity, a rover over the runaway speed, or a body axis tipped past 60 degrees."""
    first = worlds[0]
    rovers = first.index.rovers
    views = [w.views for w in worlds]
    qpos, qvel = np.stack([v.qpos for v in views]), np.stack([v.qvel for v in views])
    suspect = ~(np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1))
    speed = np.hypot(qvel[:, rovers.dof], qvel[:, rovers.dof + 1])  # RoverJoints.planar_speed
    suspect |= (speed > first.cfg.runaway_speed).any(axis=1)
    upright = np.stack([v.xmat[rovers.bodies, 8] for v in views])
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
