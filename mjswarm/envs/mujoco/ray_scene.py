"""The LIDAR's own scenes: per channel, the smallest MuJoCo model that holds what the channel sees.

``mj_multiRay`` walks, for every ray, every geom of each body whose bounding sphere the ray crosses, and the
world body's sphere spans the whole map: cast in the full scene, each of a step's 3 x N casts walked all ~160
world geoms (markers, rocks, walls) per beam, whatever its geom-group filter. Each channel casts instead in a
model of its own, built from the compiled scene: the rover shells alone on mocap bodies (posed from the
scene's rover bodies before every scan), the target markers alone (collected ones hidden there too), the
rocks and walls alone. They are the same geoms with the same sizes and poses, so every hit is the full
scene's, distance for distance (tests/test_mujoco_sensing.py). What it saves is modest, because each cast also
costs ~8-10 us before its first beam whatever the model holds: the LIDAR of a 16-env slide batch went from 0.52 to
0.46 ms per env step (with the rover-channel cull of ``RayChannel.cull``). A channel that sees
the ground (``terrain.lidar=mast_plane``'s obstacle channel) casts in the full scene, heightfield included.

The models are never stepped. Their geoms get collision bits only because MuJoCo builds a body's bounding-
volume hierarchy, which ``mj_multiRay`` culls by (bounding sphere, range cutoff, angular bounds), only for
bodies with colliding geoms; with none, every ray would test every marker.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable

import mujoco
import numpy as np

from mjswarm.sensing.mujoco_lidar import RayChannel
from mjswarm.sensing.scene_index import GROUND, ROVER, TARGET, SceneIndex


def _copy_geom(spec_body: mujoco.MjsBody, model: mujoco.MjModel, g: int, pos: np.ndarray | None = None) -> None:
    """Geom ``g`` of ``model`` (compiled values: size, local pose, group, colour) onto ``spec_body``."""
    spec_body.add_geom(
        name=model.geom(g).name, type=mujoco.mjtGeom(int(model.geom_type[g])), size=model.geom_size[g],
        pos=model.geom_pos[g] if pos is None else pos, quat=model.geom_quat[g], group=int(model.geom_group[g]),
        rgba=model.geom_rgba[g], contype=1, conaffinity=1,
    )


def _static_model(model: mujoco.MjModel, geoms: Iterable[int]) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    for g in geoms:
        _copy_geom(spec.worldbody, model, int(g))
    return spec.compile()


def _rover_model(model: mujoco.MjModel, index: SceneIndex) -> mujoco.MjModel:
    """One mocap body per rover holding a copy of its shell, at the shell's pose in its body frame."""
    spec = mujoco.MjSpec()
    for i, shell in enumerate(index.rovers.shells):
        body = spec.worldbody.add_body(name=f"rover{i}", mocap=True)
        _copy_geom(body, model, int(shell))
    return spec.compile()


class RayScene:
    """The three channel models of one scene (rovers, targets, obstacles; see ``RayLidar.channel_groups``)."""

    def __init__(self, model: mujoco.MjModel, index: SceneIndex, channel_groups: tuple[np.ndarray, ...]) -> None:
        rovers, targets, obstacles = (set(np.flatnonzero(groups).tolist()) for groups in channel_groups)
        if rovers != {ROVER} or targets != {TARGET}:
            raise ValueError(f"ray scenes cast rovers and targets channels, not groups {rovers} and {targets}")
        self.shell_bodies = model.geom_bodyid[index.rovers.shells]
        """[N] the scene body each rover's shell moves with."""
        self.rovers = _rover_model(model, index)
        self.targets = _static_model(model, index.targets)
        self.target_geoms = np.arange(len(index.targets))
        """Marker t is geom t of ``targets``."""
        self.target_rgba = model.geom_rgba[index.targets].copy()
        world = np.flatnonzero(model.geom_bodyid == 0)
        seen = world[np.isin(model.geom_group[world], sorted(obstacles))]
        self.obstacles = None if GROUND in obstacles else _static_model(model, seen)
        """None: the obstacle channel sees the ground (a heightfield) and casts in the full scene."""
        self.channel_groups = channel_groups

    def private_copy(self) -> RayScene:
        """A copy whose target markers are its own to hide; the rover and obstacle models stay shared."""
        clone = copy.copy(self)
        clone.targets = copy.deepcopy(self.targets)
        return clone

    def show_targets(self) -> None:
        self.targets.geom_group[self.target_geoms] = TARGET
        self.targets.geom_rgba[self.target_geoms] = self.target_rgba

    def hide_targets(self, which: np.ndarray, hidden_group: int) -> None:
        geoms = self.target_geoms[which]
        self.targets.geom_group[geoms] = hidden_group
        self.targets.geom_rgba[geoms, 3] = 0.0


class RayData:
    """A world's data in its ray scene: the posed rover model and the static models' data (posed once)."""

    def __init__(self, rays: RayScene) -> None:
        self.rays = rays
        self.rovers = mujoco.MjData(rays.rovers)
        self.targets = mujoco.MjData(rays.targets)
        mujoco.mj_kinematics(rays.targets, self.targets)
        self.obstacles = None if rays.obstacles is None else mujoco.MjData(rays.obstacles)
        if self.obstacles is not None:
            mujoco.mj_kinematics(rays.obstacles, self.obstacles)
        exclude = np.arange(1, len(rays.shell_bodies) + 1)  # rover i is mocap body i + 1
        self._none = np.full(len(rays.shell_bodies), -1)
        self._rovers = RayChannel(rays.rovers, self.rovers, exclude, cull=True)
        self._targets = RayChannel(rays.targets, self.targets, self._none)
        self._obstacles = None if self.obstacles is None else RayChannel(rays.obstacles, self.obstacles, self._none)
        self._shell_bodies = np.ascontiguousarray(rays.shell_bodies, dtype=np.int32)
        self._scene: tuple[mujoco.MjData, list[RayChannel], np.ndarray] | None = None
        """The channels of the last full scene cast in (``view``'s data, the channels, the pose row)."""

    def view(self, model: mujoco.MjModel, data: mujoco.MjData, scene_bodies: np.ndarray
             ) -> tuple[list[RayChannel], np.ndarray]:
        """The three channels, and the pose row (``native_rays.POSE``) by which the casts put the rover channel's
        shells where the rovers are in ``data`` (kinematics up to date) first; ``model``, ``data`` and
        ``scene_bodies`` (each rover's body there) serve a channel that casts in the full scene."""
        if self._scene is None or self._scene[0] is not data:
            obstacles = RayChannel(model, data, scene_bodies) if self._obstacles is None else self._obstacles
            rovers = self.rovers
            pose = np.array([data.xpos.ctypes.data, data.xquat.ctypes.data, model.nbody, self.rays.rovers._address,
                             rovers._address, rovers.mocap_pos.ctypes.data, rovers.mocap_quat.ctypes.data,
                             self._shell_bodies.ctypes.data, len(self._shell_bodies)], dtype=np.int64)
            self._scene = (data, [self._rovers, self._targets, obstacles], pose)
        return self._scene[1], self._scene[2]
