"""One environment's physics: a compiled scene, its MjData, the controller and the guidance step.

A guidance step sets the controller goal, runs ``substeps`` physics steps, and reads every
step's contact sensors (rover shell against shell, rock or wall). Physics health is checked at the end:
new MuJoCo warnings, non-finite state, a runaway or a tipped-over rover mark the world unstable.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from mjswarm.envs.mujoco.controller import make_controller
from mjswarm.envs.mujoco.scene import HIDDEN, TARGET, Scene
from mjswarm.envs.mujoco_config import MujocoConfig

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS
"""What a rollout starts from: time, qpos, qvel, act, plugin state (controls are passed apart)."""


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


class World:
    """A scene plus its simulation state; owns no task logic."""

    def __init__(self, scene: Scene, cfg: MujocoConfig, key: tuple | None = None) -> None:
        self.scene = scene
        self.model = scene.model
        self.index = scene.index
        self.key = key
        self.cfg = cfg
        self.data = mujoco.MjData(self.model)
        self.controller = make_controller(self.model, self.index.rovers, cfg)
        self.targets_grid: np.ndarray | None = None
        """Cached rendered target layer; None when markers changed since it was drawn."""
        m = self.model
        # The slide servos hold their setpoint: a whole guidance period is one open-loop rollout.
        # The go-to-goal controller closes the loop every control period.
        self._chunk = cfg.control_substeps if self.controller.needs_updates else cfg.substeps
        self._rollout = rollout.Rollout(nthread=0)
        self._state0 = np.empty((1, mujoco.mj_stateSize(m, _STATE)))
        self._warmstart = np.empty((1, m.nv))
        self._ctrl = np.empty((1, self._chunk, m.nu))
        self._sensors = np.empty((1, self._chunk, m.nsensordata))

    def reset(self, positions: np.ndarray, yaw: np.ndarray) -> None:
        """Rest state with rovers at ``positions`` and every target marker visible."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        m.geom_group[self.index.targets] = TARGET
        m.geom_rgba[self.index.targets] = self.index.target_rgba
        self.targets_grid = None
        self.index.rovers.place(d, positions, yaw)
        self.controller.set_goal(d, positions)
        mujoco.mj_forward(m, d)

    def hide_targets(self, which: np.ndarray) -> None:
        """Collected markers leave the sensed groups (rays, segmentation) and turn invisible."""
        geoms = self.index.targets[which]
        self.model.geom_group[geoms] = HIDDEN
        self.model.geom_rgba[geoms, 3] = 0.0
        self.targets_grid = None

    def positions(self) -> np.ndarray:
        return self.index.rovers.positions(self.data)

    def guide(self, setpoints: np.ndarray) -> GuidanceReport:
        """Drive towards ``setpoints`` [N, 2] for one guidance period."""
        m, d, cfg, ctl = self.model, self.data, self.cfg, self.controller
        ctl.set_goal(d, setpoints)
        touched = np.zeros(m.nsensordata, dtype=bool)  # any contact during the step, per sensor slot
        warned = np.zeros(len(d.warning), dtype=bool)
        done = 0
        while done < cfg.substeps and not warned.any():
            n = min(self._chunk, cfg.substeps - done)
            touched |= (self._run(n) > 0).any(axis=0)
            warned |= d.warning.number > 0  # a rollout clears the counters when it starts
            done += n
            if ctl.needs_updates:
                ctl.update(d)
        mujoco.mj_kinematics(m, d)  # sensors read the end state, not the last step's start
        index = self.index
        pairs = index.rover_pairs[touched[index.pair_sensors]]
        agent_contact = np.zeros(len(index.rovers.bodies), dtype=bool)
        agent_contact[pairs.ravel()] = True
        unstable, reason = self._health(warned)
        return GuidanceReport(
            positions=self.positions(),
            obstacle_contact=touched[index.obstacle_sensors],
            agent_contact=agent_contact,
            agent_pairs=len(pairs),
            unstable=unstable,
            reason=reason,
        )

    def _run(self, nstep: int) -> np.ndarray:
        """``nstep`` physics steps at the current controls in one C call (no GIL, no Python per step).

        ``mujoco.rollout`` starts from this data's state and warm start and leaves the data at the
        final state, so stepping this way or with ``mj_step`` gives the same trajectory bit for bit.
        Returns the sensor data after each step, [nstep, nsensordata]."""
        m, d = self.model, self.data
        mujoco.mj_getState(m, d, self._state0[0], _STATE)
        self._warmstart[0] = d.qacc_warmstart
        ctrl, sensors = self._ctrl[:, :nstep], self._sensors[:, :nstep]
        ctrl[:] = d.ctrl
        self._rollout.rollout(
            [m], [d], initial_state=self._state0, control=ctrl, nstep=nstep, initial_warmstart=self._warmstart,
            state=None, sensordata=sensors, skip_checks=True,
        )
        return sensors[0]

    def _health(self, warned: np.ndarray) -> tuple[bool, str]:
        d = self.data
        new = np.flatnonzero(warned)
        if new.size:
            names = [mujoco.mjtWarning(int(w)).name for w in new]
            return True, f"MuJoCo warnings {names}"
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            return True, "non-finite state"
        speed = self.index.rovers.planar_speed(d)
        if speed.max(initial=0.0) > self.cfg.runaway_speed:
            return True, f"runaway rover at {speed.max():.1f} m/s"
        upright = d.xmat[self.index.rovers.bodies, 8]  # z of each body's up axis
        if upright.min(initial=1.0) < 0.5:
            return True, "a rover tipped over (more than 60 degrees)"
        return False, ""
