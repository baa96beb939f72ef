"""The MuJoCo backend: MJCF scenes from layouts, setpoint control, ray-cast LIDAR, rendered occupancy.

Pieces, each in its own module: ``scene`` (Layout -> MjSpec/MjModel, geom groups, cameras),
``rover`` (registered rover entities from the packaged assets), ``controller`` (setpoints -> actuator commands),
``world`` (one environment's physics, contacts and health), ``lidar`` (mj_multiRay),
``render`` (segmentation occupancy) and ``env`` (the ``SwarmEnv`` hooks).
"""

from __future__ import annotations

import os
import sys

if "mujoco" not in sys.modules:
    # Off-screen rendering (occupancy, videos) needs a headless GL: EGL unless the caller chose
    # (MuJoCo reads MUJOCO_GL when it is first imported; osmesa is the software fallback).
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

from mjswarm.envs.mujoco.env import MujocoSwarmEnv
from mjswarm.envs.mujoco.render import OccupancyRenderer
from mjswarm.envs.mujoco.scene import GROUND, HIDDEN, ROCK, ROVER, TARGET, WALL, Scene, SceneIndex, build_scene
from mjswarm.envs.mujoco.world import World

__all__ = [
    "GROUND", "HIDDEN", "ROCK", "ROVER", "TARGET", "WALL",
    "MujocoSwarmEnv", "OccupancyRenderer", "Scene", "SceneIndex", "World", "build_scene",
]
