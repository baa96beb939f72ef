"""Rover entities: load a registered MJCF rover (``mjswarm/envs/rovers.py``, packaged assets), size and
tune it from the config, and put rovers at planar poses or read their poses back. Task logic never
looks inside a rover.

On ``env.mujoco.world=terrain`` a rover without a free joint (the slide rover: x/y slides only) gets
the vertical freedom it needs to follow the ground: a third slide joint ``z`` and a frictionless foot
sphere under its centre, the only part of it that touches the ground. It stays upright (no rotational
freedom), and on a slope the ground's normal force pulls it downhill against its servos (it *slips*:
~1-2 cm off its setpoint on a 10-15 degree slope). Free-joint rovers (diffdrive) need nothing: they
tilt and slip by their own contacts. Assets stay untouched: the freedom is added to the loaded spec.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from mjswarm.arrays import namespace
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco_config import MujocoConfig
from mjswarm.envs.rovers import RoverModel, rover_model
from mjswarm.envs.terrain import Terrain
from mjswarm.resources import rover_asset

VERTICAL_JOINT = "z"
"""Name of the slide joint added along z for terrain (after the rover's own x, y slides)."""
FOOT_RADIUS = 0.3
"""Radius (m) of the added foot: larger than the 3 cm roughness and 0.5 m samples, so the rover rides
over the surface instead of rattling in it, yet well inside the 1.05 m shell."""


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
    if mj.world == "terrain":
        follow_ground(spec)
    return spec


def follow_ground(spec: mujoco.MjSpec) -> None:
    """Give a rover without a free joint a vertical slide and a foot (module docstring); no-op otherwise."""
    body = spec.body("rover")
    if any(j.type == mujoco.mjtJoint.mjJNT_FREE or j.name == VERTICAL_JOINT for j in body.joints):
        return  # free to tilt and fall already, or a rover_file that brings its own vertical joint
    height = float(body.pos[2])  # the body frame's height above flat ground at rest
    if height < FOOT_RADIUS:
        raise ValueError(f"a rover body {height} m above the ground has no room for its {FOOT_RADIUS} m terrain foot")
    body.add_joint(name=VERTICAL_JOINT, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    # Frictionless (condim 1) and above the ground's priority 1, like the diffdrive rover's casters: the
    # servos alone move the rover in x and y, as on flat ground, and the foot only carries its weight.
    # Massless: the shell keeps the mass the slide servos were tuned for.
    body.add_geom(name="foot", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[FOOT_RADIUS, 0, 0],
                  pos=[0, 0, FOOT_RADIUS - height], mass=0.0, group=5, contype=1, conaffinity=1, condim=1,
                  priority=2, rgba=[0.3, 0.3, 0.3, 1])


class RoverJoints:
    """Where each rover's state lives in qpos/qvel, and how to set and read planar poses."""

    def __init__(self, model: mujoco.MjModel, num_rovers: int, rover: RoverModel,
                 terrain: Terrain | None = None) -> None:
        self.rover = rover
        self.terrain = terrain
        """The ground rovers are placed on (None: the plane z = 0)."""
        self.bodies = np.array([model.body(f"rover{i}/rover").id for i in range(num_rovers)])
        self.shells = np.array([model.geom(f"rover{i}/shell").id for i in range(num_rovers)])
        first = model.body_jntadr[self.bodies]
        self.free = model.jnt_type[first[0]] == mujoco.mjtJoint.mjJNT_FREE
        self.vertical = bool(num_rovers) and mujoco.mj_name2id(
            model, mujoco.mjtObj.mjOBJ_JOINT, f"rover0/{VERTICAL_JOINT}") >= 0
        """Slide rovers with the vertical joint of terrain (qpos: x, y, z)."""
        self.qpos = model.jnt_qposadr[first]
        self.dof = model.jnt_dofadr[first]
        self.home = model.body_pos[self.bodies].copy()  # body frame at qpos = 0 (slide rovers)
        self._shell_radius = model.geom_size[self.shells, 0].tolist()
        self.actuators = np.array(
            [[model.actuator(f"rover{i}/{a}").id for a in self.actuator_names] for i in range(num_rovers)]
        )

    @property
    def actuator_names(self) -> tuple[str, str]:
        """The two actuators of each rover, in the controller's order (from the registry)."""
        return self.rover.actuators

    def place(self, data: mujoco.MjData, xy: np.ndarray, yaw: np.ndarray) -> None:
        """Put rovers at planar poses (xy [N, 2], yaw [N]) at rest on the ground; call mj_forward afterwards.

        On terrain a free rover's chassis is tilted onto the local slope (normal from the heights one shell
        radius around it) and raised so that its frame sits its flat-ground height above the surface along
        that normal; its x, y stay exactly ``xy``."""
        for i in range(len(self.bodies)):
            q = self.qpos[i]
            if self.free and self.terrain is not None:
                z, quat = self._on_slope(xy[i], yaw[i], self.home[i, 2], self._shell_radius[i])
                data.qpos[q:q + 3] = (xy[i, 0], xy[i, 1], z)
                data.qpos[q + 3:q + 7] = quat
            elif self.free:
                data.qpos[q:q + 3] = (xy[i, 0], xy[i, 1], self.home[i, 2])
                data.qpos[q + 3:q + 7] = (np.cos(yaw[i] / 2), 0.0, 0.0, np.sin(yaw[i] / 2))
            else:
                data.qpos[q:q + 2] = xy[i] - self.home[i, :2]
                if self.vertical:  # the frame's home height is its rest height over z = 0
                    data.qpos[q + 2] = 0.0 if self.terrain is None else float(self.terrain.height_at(xy[i]))
        data.qvel[:] = 0.0
        data.ctrl[:] = 0.0
        if not self.free:
            data.ctrl[self.actuators.ravel()] = data.qpos[np.stack([self.qpos, self.qpos + 1], 1).ravel()]

    def flat_qpos(self, xy, yaw, home=None) -> tuple[np.ndarray, object]:
        """Where and what ``place`` writes for rovers at planar poses on flat ground, over any leading batch and in
        the array library of ``xy`` [..., N, 2] and ``yaw`` [..., N]: (qpos addresses [N, k], values [..., N, k]);
        ``home``: ``self.home`` in that library (a free rover's frame height, a slide rover's frame at qpos 0)."""
        if self.vertical:
            raise ValueError("flat_qpos: these slide rovers have terrain's vertical joint; place them with place()")
        xp = namespace(xy)
        home = self.home if home is None else home
        if not self.free:
            return self.qpos[:, None] + np.arange(2), xy - home[:, :2]
        zero = xp.zeros_like(yaw)
        height = zero + home[:, 2]
        value = xp.stack([xy[..., 0], xy[..., 1], height, xp.cos(yaw / 2), zero, zero, xp.sin(yaw / 2)], axis=-1)
        return self.qpos[:, None] + np.arange(7), value

    def poses_in(self, states: np.ndarray, nq: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """From full-physics states [..., nstate] (time, qpos, qvel, ...; e.g. [T, nstate] or [E, T, nstate]):
        rover centres [..., N, 2], body heights [..., N] (free-joint rovers and slide rovers on terrain; None for
        slide rovers on flat ground, which cannot leave the plane) and planar speeds [..., N]."""
        qpos, qvel = states[..., 1:1 + nq], states[..., 1 + nq:]
        if self.free:
            xy = np.stack([qpos[..., self.qpos], qpos[..., self.qpos + 1]], axis=-1)
            z = qpos[..., self.qpos + 2]
        else:
            xy = np.stack([qpos[..., self.qpos], qpos[..., self.qpos + 1]], axis=-1) + self.home[:, :2]
            z = qpos[..., self.qpos + 2] + self.home[:, 2] if self.vertical else None
        speed = np.hypot(qvel[..., self.dof], qvel[..., self.dof + 1])
        return xy, z, speed

    def positions(self, data: mujoco.MjData) -> np.ndarray:
        """[N, 2] rover centres from the body frames (valid after kinematics)."""
        return data.xpos[self.bodies, :2].copy()

    def headings(self, data: mujoco.MjData) -> np.ndarray:
        """[N] yaw of each rover from its body frame."""
        mat = data.xmat[self.bodies]
        return np.arctan2(mat[:, 3], mat[:, 0])

    def _on_slope(self, xy: np.ndarray, yaw: float, height: float, reach: float) -> tuple[float, np.ndarray]:
        """(frame z, quaternion) of a chassis at rest on the terrain at ``xy`` heading ``yaw``."""
        t = self.terrain
        probes = xy + np.array([[reach, 0.0], [-reach, 0.0], [0.0, reach], [0.0, -reach]])
        east, west, north, south = t.height_at(probes)
        normal = np.array([-(east - west) / (2 * reach), -(north - south) / (2 * reach), 1.0])
        normal /= np.linalg.norm(normal)
        # The tilt turns +z onto the normal about the horizontal axis z x n; the yaw turns about z first.
        axis = np.array([-normal[1], normal[0], 0.0])
        sin = np.linalg.norm(axis)
        angle = np.arctan2(sin, normal[2])
        tilt = np.concatenate([[np.cos(angle / 2)], (np.sin(angle / 2) / sin) * axis if sin > 0 else np.zeros(3)])
        turn = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, tilt, turn)
        return float(t.height_at(xy)) + height / normal[2], quat

    def planar_speed(self, data: mujoco.MjData) -> np.ndarray:
        """[N] linear speed in the plane of each rover's root joint."""
        v = np.stack([data.qvel[self.dof], data.qvel[self.dof + 1]], axis=1)
        return np.hypot(v[:, 0], v[:, 1])
