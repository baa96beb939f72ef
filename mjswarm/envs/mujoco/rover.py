"""Rover entities: load a registered MJCF rover (``mjswarm/envs/rovers.py``, packaged assets), size and
tune it from the config, and put rovers at planar poses or read their poses back. Task logic never
looks inside a rover."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco_config import MujocoConfig
from mjswarm.envs.rovers import RoverModel, rover_model
from mjswarm.resources import rover_asset


def rover_file(cfg: EnvConfig) -> Path:
    """The MJCF file of the configured rover: ``env.mujoco.rover_file``, else the registry's asset."""
    mj = cfg.mujoco
    return Path(mj.rover_file) if mj.rover_file is not None else rover_asset(rover_model(mj.rover).asset)


def _tune_position_servo(act: mujoco.MjsActuator, mj: MujocoConfig) -> None:
    # Position servo: force = kp (ctrl - q) - kv qdot.
    act.gainprm[0] = mj.kp
    act.biasprm[1] = -mj.kp
    act.biasprm[2] = -mj.kv
    act.forcerange = [-mj.force_limit, mj.force_limit]


def _tune_wheel_velocity(act: mujoco.MjsActuator, mj: MujocoConfig) -> None:
    # Velocity servo: torque = kv (ctrl - qdot).
    act.gainprm[0] = mj.wheel_gain
    act.biasprm[2] = -mj.wheel_gain
    act.forcerange = [-mj.wheel_torque_limit, mj.wheel_torque_limit]


TUNINGS: dict[str, Callable[[mujoco.MjsActuator, MujocoConfig], None]] = {
    "position_servo": _tune_position_servo,
    "wheel_velocity": _tune_wheel_velocity,
}
"""The registry's actuator tunings (``RoverModel.tuning``): each sets one actuator from ``env.mujoco``."""


def load_rover(cfg: EnvConfig) -> mujoco.MjSpec:
    """The rover MJCF as a spec, with shell radius, mass and actuator settings from ``cfg``."""
    path = rover_file(cfg)
    if not path.is_file():
        raise FileNotFoundError(f"rover model {path} does not exist (env.mujoco.rover / rover_file)")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:  # MuJoCo's XML parser: the message has no file name of ours
        raise ValueError(f"rover model {path} is not valid MJCF: {' '.join(str(exc).split())}") from None
    if spec.body("rover") is None or spec.geom("shell") is None:
        raise ValueError(f"{path}: a rover model needs a body named 'rover' with a geom named 'shell'")
    mj = cfg.mujoco
    shell = spec.geom("shell")
    shell.size[0] = cfg.rover_radius
    shell.mass = mj.rover_mass
    tune = TUNINGS[rover_model(mj.rover).tuning]
    for act in spec.actuators:
        tune(act, mj)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return spec


class RoverJoints:
    """Where each rover's state lives in qpos/qvel, and how to set and read planar poses."""

    def __init__(self, model: mujoco.MjModel, num_rovers: int, rover: RoverModel) -> None:
        self.rover = rover
        self.bodies = np.array([model.body(f"rover{i}/rover").id for i in range(num_rovers)])
        self.shells = np.array([model.geom(f"rover{i}/shell").id for i in range(num_rovers)])
        first = model.body_jntadr[self.bodies]
        self.free = model.jnt_type[first[0]] == mujoco.mjtJoint.mjJNT_FREE
        self.qpos = model.jnt_qposadr[first]
        self.dof = model.jnt_dofadr[first]
        self.home = model.body_pos[self.bodies].copy()  # body frame at qpos = 0 (slide rovers)
        self.actuators = np.array(
            [[model.actuator(f"rover{i}/{a}").id for a in self.actuator_names] for i in range(num_rovers)]
        )

    @property
    def actuator_names(self) -> tuple[str, str]:
        """The two actuators of each rover, in the controller's order (from the registry)."""
        return self.rover.actuators

    def place(self, data: mujoco.MjData, xy: np.ndarray, yaw: np.ndarray) -> None:
        """Put rovers at planar poses (xy [N, 2], yaw [N]) at rest; call mj_forward afterwards."""
        for i in range(len(self.bodies)):
            q = self.qpos[i]
            if self.free:
                data.qpos[q:q + 3] = (xy[i, 0], xy[i, 1], self.home[i, 2])
                data.qpos[q + 3:q + 7] = (np.cos(yaw[i] / 2), 0.0, 0.0, np.sin(yaw[i] / 2))
            else:
                data.qpos[q:q + 2] = xy[i] - self.home[i, :2]
        data.qvel[:] = 0.0
        data.ctrl[:] = 0.0
        if not self.free:
            data.ctrl[self.actuators.ravel()] = data.qpos[np.stack([self.qpos, self.qpos + 1], 1).ravel()]

    def poses_in(self, states: np.ndarray, nq: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """From full-physics states [T, nstate] (time, qpos, qvel, ...): rover centres [T, N, 2], heights
        [T, N] (free-joint rovers; None for slide rovers, which cannot leave the plane) and planar speeds [T, N]."""
        qpos, qvel = states[:, 1:1 + nq], states[:, 1 + nq:]
        if self.free:
            xy = np.stack([qpos[:, self.qpos], qpos[:, self.qpos + 1]], axis=-1)
            z = qpos[:, self.qpos + 2]
        else:
            xy = np.stack([qpos[:, self.qpos], qpos[:, self.qpos + 1]], axis=-1) + self.home[:, :2]
            z = None
        speed = np.hypot(qvel[:, self.dof], qvel[:, self.dof + 1])
        return xy, z, speed

    def positions(self, data: mujoco.MjData) -> np.ndarray:
        """[N, 2] rover centres from the body frames (valid after kinematics)."""
        return data.xpos[self.bodies, :2].copy()

    def headings(self, data: mujoco.MjData) -> np.ndarray:
        """[N] yaw of each rover from its body frame."""
        mat = data.xmat[self.bodies]
        return np.arctan2(mat[:, 3], mat[:, 0])

    def planar_speed(self, data: mujoco.MjData) -> np.ndarray:
        """[N] linear speed in the plane of each rover's root joint."""
        v = np.stack([data.qvel[self.dof], data.qvel[self.dof + 1]], axis=1)
        return np.hypot(v[:, 0], v[:, 1])
