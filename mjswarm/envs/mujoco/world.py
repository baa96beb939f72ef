"""One environment's physics: a compiled scene, its MjData, the controller and the guidance step.

A guidance step sets the controller goal, runs ``substeps`` physics steps, and watches every
step's contacts (rover shell against shell, rock or wall). Physics health is checked at the end:
new MuJoCo warnings, non-finite state, a runaway or a tipped-over rover mark the world unstable.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjswarm.envs.mujoco.controller import make_controller
from mjswarm.envs.mujoco.scene import HIDDEN, TARGET, Scene
from mjswarm.envs.mujoco_config import MujocoConfig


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
        n = len(self.index.rovers.bodies)
        self.targets_grid: np.ndarray | None = None
        """Cached rendered target layer; None when markers changed since it was drawn."""
        self._touch = np.zeros((n, n), dtype=bool)
        self._obstacle = np.zeros(n, dtype=bool)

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
        m, d, cfg = self.model, self.data, self.cfg
        warnings_before = d.warning.number.copy()
        self._touch[:] = False
        self._obstacle[:] = False
        ctl = self.controller
        ctl.set_goal(d, setpoints)
        every = cfg.control_substeps if ctl.needs_updates else cfg.substeps
        contacts = []  # geom pairs of every step's contacts, classified once at the end
        done = 0
        while done < cfg.substeps:
            for _ in range(min(every, cfg.substeps - done)):
                mujoco.mj_step(m, d)
                if d.ncon:
                    contacts.append(d.contact.geom.copy())
                done += 1
            if ctl.needs_updates:
                ctl.update(d)
        mujoco.mj_kinematics(m, d)  # sensors read the end state, not the last step's start
        if contacts:
            self._record_contacts(np.concatenate(contacts), self.index.shell_owner, self.index.is_obstacle)
        unstable, reason = self._health(warnings_before)
        touch = self._touch | self._touch.T
        return GuidanceReport(
            positions=self.positions(),
            obstacle_contact=self._obstacle.copy(),
            agent_contact=touch.any(axis=1),
            agent_pairs=int(np.triu(touch, 1).sum()),
            unstable=unstable,
            reason=reason,
        )

    def _record_contacts(self, pairs: np.ndarray, owner: np.ndarray, obstacle: np.ndarray) -> None:
        a, b = owner[pairs[:, 0]], owner[pairs[:, 1]]
        both = (a >= 0) & (b >= 0)
        if both.any():
            self._touch[a[both], b[both]] = True
        hit = (a >= 0) & obstacle[pairs[:, 1]]
        self._obstacle[a[hit]] = True
        hit = (b >= 0) & obstacle[pairs[:, 0]]
        self._obstacle[b[hit]] = True

    def _health(self, warnings_before: np.ndarray) -> tuple[bool, str]:
        d = self.data
        new = np.flatnonzero(d.warning.number > warnings_before)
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
