"""What the MuJoCo sensors know of a scene: the geom groups that tell classes apart, and the index of
geoms and bodies by role.

``mjswarm/envs/mujoco/scene.py`` builds scenes with these groups and indexes them here; the ray-cast
LIDAR (``mujoco_lidar.py``) and the segmentation renders (``mujoco_occupancy.py``) read them. A leaf:
it imports nothing of mjswarm, so the sensors and the backend both stand on it.

    0 ground | 1 rover shells | 2 rocks | 3 targets | 4 walls | 5 never sensed (hidden
    targets, wheels, casters, decorations)
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    import mujoco

GROUND, ROVER, ROCK, TARGET, WALL, HIDDEN = range(6)
CLASS_OF_GROUP = {ROVER: 0, TARGET: 1, ROCK: 2}
"""Occupancy channel (agents, targets, rocks) of each sensed geom group."""


class SceneRovers(Protocol):
    """What the index reads of a scene's rovers (``mjswarm.envs.mujoco.rover.RoverJoints``, which also
    sets and reads their poses)."""

    bodies: np.ndarray
    """[N] body id of each rover."""
    shells: np.ndarray
    """[N] geom id of each rover's shell."""


class SceneIndex:
    """Geom and body ids by role, and per-geom lookup tables for contacts and segmentation."""

    def __init__(self, model: mujoco.MjModel, rovers: SceneRovers, num_targets: int, num_rocks: int) -> None:
        num_rovers = len(rovers.shells)
        self.rovers = rovers
        self.targets = np.array([model.geom(f"target{t}").id for t in range(num_targets)], dtype=np.int64)
        self.rocks = np.array([model.geom(f"rock{k}").id for k in range(num_rocks)], dtype=np.int64)
        self.walls = np.array([model.geom(f"wall_{s}").id for s in ("west", "east", "south", "north")])
        n = model.ngeom
        self.shell_owner = np.full(n, -1, dtype=np.int64)
        """Rover index of each shell geom, -1 for every other geom."""
        self.shell_owner[self.rovers.shells] = np.arange(num_rovers)
        self.is_obstacle = np.zeros(n, dtype=bool)
        """Rocks and walls: a shell touching one of these is an obstacle collision."""
        self.is_obstacle[self.rocks] = True
        self.is_obstacle[self.walls] = True
        self.geom_class = np.full(n + 1, -1, dtype=np.int8)
        """Occupancy channel of each geom id (last entry: background, -1)."""
        self.geom_class[self.rovers.shells] = 0
        self.geom_class[self.targets] = 1
        self.geom_class[self.rocks] = 2
        cls = self.geom_class[:n].astype(np.int64)
        self.class_bits: list[int] = np.where(cls >= 0, 1 << np.maximum(cls, 0), 0).tolist()
        """Per geom id: 1 << occupancy channel, 0 for unsensed geoms (the renderer's id colours)."""
        self.is_disc: list[bool] = (self.geom_class[:n] == 0).tolist()
        """Per geom id: rover shells, which the occupancy renderer draws as four offset discs."""
        self.target_rgba = model.geom_rgba[self.targets].copy()
        self.obstacle_sensors = np.array(
            [model.sensor_adr[model.sensor(f"contact/obstacle{i}").id] for i in range(num_rovers)], dtype=np.int64
        )
        """sensordata index of each rover's count of shell contacts with rocks and walls."""
        self.shell_sensors = np.array(
            [model.sensor_adr[model.sensor(f"contact/shell{i}").id] for i in range(num_rovers)], dtype=np.int64
        )
        """sensordata index of each rover's count of all its shell contacts (rocks, walls, rovers)."""
