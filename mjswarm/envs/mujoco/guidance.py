"""The guidance step of a batch of worlds: one native call per chunk of physics steps, the rest over batch arrays.

A guidance step runs in chunks (the slide rover: one chunk, its servos hold the setpoint; diffdrive: one per
control period). Each chunk of every world still going is one compiled call (``run_chunk``:
``native_steps.step_worlds``, ``mujoco.rollout``'s loop over all the worlds, which leaves each MjData, warm start
included, where ``mj_step`` would) that writes every step's state and sensors into [W, ...] arrays; the same
loop writes each world's controls first, screens its states for faults and, after the last chunk, computes its
end-state kinematics, positions and health screen. Everything between the calls runs once over those arrays
instead of once per world: the exact per-world fault check where a screen flags one, the obstacle-contact flags,
which worlds had touching rovers, and the go-to-goal controller's commands. Every operation is element-wise per
world, so each world's trajectory, flags and messages are the ones it gets stepped alone (``World.guide`` is this
function over one world). With physics threads (``env.mujoco.workers``) the Python stays on the calling thread
and each chunk's native loop runs on all of them (``mjswarm.native_team``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mjswarm.envs.mujoco.native_steps import (
    NWARNING,
    add_touching_pairs,
    finish_worlds,
    rover_poses,
    step_worlds,
)
from mjswarm.native_team import SERIAL, NativeTeam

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
    cfg, index, ctl = first.cfg, first.index, first.controller
    e, n_rovers = len(worlds), len(index.rovers.bodies)
    handles = np.stack([w.handles for w in worlds])
    updates = ctl.needs_updates
    # the slide servos take the setpoints at once; the go-to-goal controller's commands follow from the poses.
    if updates:
        controls = update_controllers(first, handles, setpoints)
    else:  # each world's slide joints are relative to its own rover homes (its layout's starts)
        controls = ctl.controls(setpoints, np.stack([w.index.rovers.home for w in worlds]))
    obstacle = np.zeros((e, n_rovers), dtype=bool)
    pairs = np.zeros((e, n_rovers, n_rovers), dtype=bool)  # [i, j], i < j: rovers i and j touched
    warned = np.zeros((e, NWARNING), dtype=bool)
    positions = np.empty((e, n_rovers, 2))
    suspect = np.zeros(e, dtype=bool)
    finished = np.zeros(e, dtype=bool)
    faults = [""] * e
    going = np.arange(e)
    done = 0
    while done < cfg.substeps and going.size:
        n = min(first._chunk, cfg.substeps - done)
        last = done + n == cfg.substeps
        chunk = run_chunk(first, handles[going], n, team, controls, finish=last)
        sensors, states = chunk.sensors, chunk.states
        for a in np.flatnonzero(chunk.flagged):
            faults[going[a]] = worlds[going[a]]._fault(states[a, 1:])
        obstacle[going] |= (sensors[..., index.obstacle_sensors] > 0).any(axis=1)
        # a shell's contacts minus its obstacle contacts are contacts with other shells
        rover = sensors[..., index.shell_sensors] > sensors[..., index.obstacle_sensors]  # [A, n, N]
        touch = np.flatnonzero(rover.any(axis=(1, 2)))
        if touch.size:
            found = pairs[going[touch]]
            add_touching_pairs(np.stack([worlds[going[a]].pair_handles for a in touch]), states[touch, :n],
                               rover[touch], index.rovers.shells, found)
            pairs[going[touch]] = found
        warned[going] |= chunk.warned  # counted from zero at each chunk's start
        done += n
        if last:
            positions[going], suspect[going], finished[going] = chunk.positions, chunk.suspect, True
            break
        stopped = warned[going].any(axis=1) | np.array([bool(faults[i]) for i in going])
        if updates:  # the next chunk's commands
            controls = update_controllers(first, handles[going], setpoints[going])[~stopped]
        going = going[~stopped]
    early = np.flatnonzero(~finished)  # stopped before the last chunk
    if early.size:
        early_positions, early_suspect = positions[early], suspect[early]
        finish_worlds(handles[early], first.screen, early_positions, early_suspect)
        positions[early], suspect[early] = early_positions, early_suspect
    unhealthy = warned.any(axis=1) | suspect
    reasons = faults
    for i in np.flatnonzero(unhealthy):
        if not faults[i]:
            reasons[i] = worlds[i]._health(warned[i])[1]
    agent_contact = pairs.any(axis=2) | pairs.any(axis=1)
    return GuidanceReports(positions, obstacle, agent_contact, pairs.sum(axis=(1, 2)),
                           np.array([bool(r) for r in reasons]), reasons)


@dataclass
class Chunk:
    """What ``run_chunk`` returns for W worlds stepped T times."""

    sensors: np.ndarray
    """[W, T, nsensordata] after each step."""
    states: np.ndarray
    """[W, T + 1, nstate]: row 0 the chunk's start."""
    warned: np.ndarray
    """[W, NWARNING]: which MuJoCo warnings fired (a world stops stepping at its first)."""
    flagged: np.ndarray
    """[W] bool: worlds the fault screen hands to ``World._fault``."""
    positions: np.ndarray
    """[W, N, 2] rover centres at the end (the last chunk of a guidance step only)."""
    suspect: np.ndarray
    """[W] bool: end states ``World._health`` must look at (the last chunk only)."""


def run_chunk(world: World, handles: np.ndarray, nstep: int, team: NativeTeam = SERIAL,
              controls: np.ndarray | None = None, finish: bool = False) -> Chunk:
    """``nstep`` physics steps of the worlds of ``handles`` [W, HANDLES] (each like ``world``: one rover model and
    world config), first setting their controllers' actuators to ``controls`` [W, K] (None: the controls stay), in
    one native loop that the ``team``'s threads run together; with ``finish``, the end of the guidance step too
    (its kinematics, positions and end-state screen)."""
    m, ctl = world.model, world.controller
    w, n = len(handles), len(world.index.rovers.bodies)
    states = np.empty((w, nstep + 1, world.nstate))
    sensors = np.empty((w, nstep, m.nsensordata))
    chunk = Chunk(sensors, states, np.empty((w, NWARNING), dtype=bool), np.empty(w, dtype=bool),
                  np.empty((w, n, 2)), np.zeros(w, dtype=bool))
    if controls is None:
        index, controls = np.zeros(0, dtype=np.int64), np.zeros((w, 0))
    else:
        index = ctl.actuators.ravel().astype(np.int64)
    team.run(step_worlds, handles, nstep, m.nsensordata, index, controls, world.screen, finish, states, sensors,
             chunk.warned, chunk.flagged, chunk.positions, chunk.suspect)
    return chunk


def update_controllers(world: World, handles: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """[W, K] the go-to-goal commands of the worlds of ``handles`` [W, HANDLES] (each like ``world``) towards
    ``goals`` [W, N, 2] from their current poses, in one element-wise pass (``run_chunk`` writes them)."""
    ctl = world.controller
    pos, axis, act = rover_poses(handles, world.index.rovers.bodies, ctl.act.astype(np.int64))
    yaw = np.arctan2(axis[..., 1], axis[..., 0])  # RoverJoints.headings
    return ctl.commands(pos, yaw, goals, act if ctl.ramped else None).reshape(len(handles), -1)
