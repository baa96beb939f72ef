"""The MuJoCo backend: MJCF scenes from layouts, setpoint control, ray-cast LIDAR, rendered occupancy.

Pieces, each in its own module: ``scene`` (Layout -> MjSpec/MjModel, cameras), ``ground``
(the plane or the terrain's heightfield, and objects standing on it),
``rover`` (registered rover entities from the packaged assets), ``controller`` (setpoints -> actuator commands),
``world`` (one environment's physics, contacts and health) and ``env`` (the ``SwarmEnv`` hooks). Its sensors
live with the analytic ones: mjswarm/sensing/mujoco_lidar.py (mj_multiRay) and mujoco_occupancy.py
(segmentation renders), over the geom groups and scene index of mjswarm/sensing/scene_index.py.
"""

from __future__ import annotations

from mjswarm.gl import select_gl_backend

select_gl_backend(strict=False)  # before mujoco is first imported: it binds its GL backend then

from mjswarm.envs.mujoco.env import MujocoSwarmEnv  # noqa: E402
from mjswarm.envs.mujoco.scene import Scene, build_scene  # noqa: E402
from mjswarm.envs.mujoco.world import World  # noqa: E402
from mjswarm.sensing.mujoco_occupancy import OccupancyRenderer  # noqa: E402
from mjswarm.sensing.scene_index import GROUND, HIDDEN, ROCK, ROVER, TARGET, WALL, SceneIndex  # noqa: E402

__all__ = ["GROUND", "HIDDEN", "ROCK", "ROVER", "TARGET", "WALL", "MujocoSwarmEnv", "OccupancyRenderer", "Scene",
           "SceneIndex", "World", "build_scene"]
