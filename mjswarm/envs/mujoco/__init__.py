"""The MuJoCo backend: MJCF scenes from layouts, setpoint control, ray-cast LIDAR, rendered occupancy.

Pieces, each in its own module: ``scene`` (Layout -> MjSpec/MjModel, geom groups, cameras), ``ground``
(the plane or the terrain's heightfield, and objects standing on it),
``rover`` (registered rover entities from the packaged assets), ``controller`` (setpoints -> actuator commands),
``world`` (one environment's physics, contacts and health) and ``env`` (the ``SwarmEnv`` hooks). Its sensors
live with the analytic ones: mjswarm/sensing/mujoco_lidar.py (mj_multiRay) and mujoco_occupancy.py
(segmentation renders).

The names below load on first use, so that the sensors can import ``scene`` without this package
importing them back.
"""

from __future__ import annotations

import importlib

from mjswarm.gl import select_gl_backend

select_gl_backend(strict=False)  # before mujoco is first imported: it binds its GL backend then

_EXPORTS = {
    "MujocoSwarmEnv": "mjswarm.envs.mujoco.env",
    "OccupancyRenderer": "mjswarm.sensing.mujoco_occupancy",
    "World": "mjswarm.envs.mujoco.world",
    **{name: "mjswarm.envs.mujoco.scene"
       for name in ("GROUND", "HIDDEN", "ROCK", "ROVER", "TARGET", "WALL", "Scene", "SceneIndex", "build_scene")},
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value
