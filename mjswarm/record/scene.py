"""A MuJoCo scene of a layout for replaying episodes: ground, walls, rocks, rovers, target markers.

Rovers are mocap bodies so any recorded trajectory (kinematic or mujoco backend) is replayed by
writing ``mocap_pos`` and calling ``mj_forward``; collected markers are hidden with alpha 0.
Geom groups follow the mujoco backend: ground 0, rovers 1, rocks and walls 2, targets 3.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mjswarm.layout import Layout

GROUND, ROVERS, ROCKS, TARGETS = 0, 1, 2, 3
ROVER_HEIGHT = 0.6
TARGET_RGBA = (0.15, 0.75, 0.25, 1.0)
ROCK_RGBA = (0.45, 0.42, 0.40, 1.0)
WALL_RGBA = (0.35, 0.33, 0.32, 1.0)


def rover_colours(n: int) -> np.ndarray:
    """[n, 4] RGBA: matplotlib's tab10 cycle, so videos match the figures."""
    tab10 = np.array([
        (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
        (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
    ]) / 255.0
    rgb = tab10[np.arange(n) % 10]
    return np.concatenate([rgb, np.ones((n, 1))], axis=1)


class ReplayScene:
    """The compiled model and data of one layout, with setters for rover poses and markers."""

    def __init__(self, layout: Layout, params: dict, max_size: int = 1080) -> None:
        self.layout = layout
        self.params = params
        self.model = self._build(layout, params, max_size).compile()
        self.data = mujoco.MjData(self.model)
        n = len(layout.agents)
        self.rover_mocap = np.array([self.model.body(f"rover{i}").mocapid[0] for i in range(n)])
        self.target_geoms = np.array([self.model.geom(f"target{k}").id for k in range(len(layout.targets))], dtype=int)
        self.rover_bodies = np.array([self.model.body(f"rover{i}").id for i in range(n)])

    @staticmethod
    def _build(layout: Layout, params: dict, max_size: int) -> mujoco.MjSpec:
        w, h = layout.map_size
        rock_h = float(params.get("rock_height", 1.5))
        wall_t = float(params.get("wall_thickness", 1.0))
        marker_h = float(params.get("marker_height", 0.8))
        spec = mujoco.MjSpec()
        spec.modelname = "mjswarm_replay"
        spec.visual.global_.offwidth = max_size
        spec.visual.global_.offheight = max_size
        spec.visual.headlight.ambient = [0.45, 0.45, 0.45]
        spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
        spec.visual.headlight.specular = [0, 0, 0]
        spec.add_material(name="matte", specular=0.0, shininess=0.0, reflectance=0.0)
        world = spec.worldbody
        # Directional and matte: a point light over an orthographic view leaves a white hot spot.
        world.add_light(type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, dir=[0.3, 0.4, -1], castshadow=False,
                        diffuse=[0.5, 0.5, 0.5], specular=[0, 0, 0])
        # A plain plane drawn as few quads (size[2] is the render grid spacing): a fine grid costs
        # llvmpipe ~50-100 ms a frame.
        world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[w / 2, h / 2, 0],
                       size=[w / 2 + wall_t + 4, h / 2 + wall_t + 4, max(w, h)], rgba=[0.82, 0.72, 0.58, 1],
                       group=GROUND, material="matte")
        walls = [
            (w / 2, -wall_t / 2, w / 2 + wall_t, wall_t / 2), (w / 2, h + wall_t / 2, w / 2 + wall_t, wall_t / 2),
            (-wall_t / 2, h / 2, wall_t / 2, h / 2), (w + wall_t / 2, h / 2, wall_t / 2, h / 2),
        ]
        for k, (x, y, sx, sy) in enumerate(walls):
            world.add_geom(name=f"wall{k}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[x, y, rock_h / 2],
                           size=[sx, sy, rock_h / 2], rgba=list(WALL_RGBA), group=ROCKS, material="matte")
        for k, (x0, y0, x1, y1) in enumerate(layout.obstacles):
            world.add_geom(name=f"rock{k}", type=mujoco.mjtGeom.mjGEOM_BOX,
                           pos=[(x0 + x1) / 2, (y0 + y1) / 2, rock_h / 2],
                           size=[(x1 - x0) / 2, (y1 - y0) / 2, rock_h / 2], rgba=list(ROCK_RGBA),
                           group=ROCKS, material="matte")
        radius = float(params.get("target_radius", 1.0))
        for k, (x, y) in enumerate(layout.targets):
            # Boxes, not cylinders: 140 cylinders cost llvmpipe ~3x more than 140 boxes.
            world.add_geom(name=f"target{k}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[x, y, marker_h / 2],
                           size=[radius * 0.5, radius * 0.5, marker_h / 2], rgba=list(TARGET_RGBA), group=TARGETS,
                           material="matte", contype=0, conaffinity=0)
        r = float(params.get("rover_radius", 1.05))
        for i, ((x, y), rgba) in enumerate(zip(layout.agents, rover_colours(len(layout.agents)))):
            body = world.add_body(name=f"rover{i}", pos=[x, y, ROVER_HEIGHT / 2], mocap=True)
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r, ROVER_HEIGHT / 2, 0], rgba=list(rgba),
                          group=ROVERS, material="matte", contype=0, conaffinity=0)
            # A nose shows the heading (direction of the last move).
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.6 * r, 0, ROVER_HEIGHT / 2 + 0.05],
                          size=[0.35 * r, 0.15 * r, 0.06], rgba=[0.1, 0.1, 0.1, 1], group=ROVERS,
                          material="matte", contype=0, conaffinity=0)
        span = max(w, h) + 2 * wall_t + 2
        world.add_camera(name="top", pos=[w / 2, h / 2, 100], proj=mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC,
                         fovy=span)
        return spec

    def set_state(self, positions: np.ndarray, alive: np.ndarray, heading: np.ndarray) -> None:
        """Place the rovers at ``positions`` [N, 2] facing ``heading`` [N] (rad), show markers ``alive`` [M]."""
        d = self.data
        d.mocap_pos[self.rover_mocap, :2] = positions
        d.mocap_pos[self.rover_mocap, 2] = ROVER_HEIGHT / 2
        half = np.asarray(heading) / 2
        zero = np.zeros_like(half)
        d.mocap_quat[self.rover_mocap] = np.stack([np.cos(half), zero, zero, np.sin(half)], axis=1)
        self.model.geom_rgba[self.target_geoms, 3] = np.where(alive, 1.0, 0.0)  # alpha 0: not drawn
        mujoco.mj_forward(self.model, d)

    @property
    def centre(self) -> np.ndarray:
        w, h = self.layout.map_size
        return np.array([w / 2, h / 2, 0.0])

    @property
    def extent(self) -> float:
        return math.hypot(*self.layout.map_size)
