"""Layout -> MJCF scene, built in code with ``mujoco.MjSpec`` (no task logic here).

An arena (ground, four walls whose inner faces are the map edges, lights, cameras), rocks as
boxes with height, what the scenario adds (``Scenario.add_to_scene``: exploration's target markers,
which rovers drive through without contacts) and rover entities attached from assets/. Geom
groups tell classes apart for rays and segmentation:

    0 ground | 1 rover shells | 2 rocks | 3 targets | 4 walls | 5 never sensed (hidden
    targets, wheels, casters, decorations)

Walls get their own group so the top-down occupancy render (which must not show them) needs
no per-geom filtering; the LIDAR's obstacle channel casts against groups 2 and 4 together.

Collision flags come from contact sensors (``found``), evaluated at every physics step inside
MuJoCo, two per rover (linear in the swarm size): its shell against the world body (rocks and
walls; the ground and markers never collide with a shell) and its shell against anything.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco.rover import RoverJoints, load_rover
from mjswarm.envs.rovers import RoverModel, rover_model
from mjswarm.layout import Layout
from mjswarm.scenarios import scenario_type

GROUND, ROVER, ROCK, TARGET, WALL, HIDDEN = range(6)
CLASS_OF_GROUP = {ROVER: 0, TARGET: 1, ROCK: 2}
"""Occupancy channel (agents, targets, rocks) of each sensed geom group."""

GROUND_GRID = 10.0
"""Render grid spacing of the ground plane in metres (visual only)."""
_FOUND = 1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND)
"""Contact sensor data bit: the number of matching contacts."""
_CAMERA_HEIGHT = 30.0
_TARGET_RGBA = (1.0, 0.85, 0.1, 0.6)
_ROCK_RGBA = (0.45, 0.38, 0.32, 1.0)
_WALL_RGBA = (0.35, 0.35, 0.4, 1.0)


@dataclass
class Scene:
    """A compiled scene and where its pieces are."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    index: SceneIndex

    def to_xml(self) -> str:
        return self.spec.to_xml()


class SceneIndex:
    """Geom and body ids by role, and per-geom lookup tables for contacts and segmentation."""

    def __init__(self, model: mujoco.MjModel, num_rovers: int, num_targets: int, num_rocks: int,
                 rover: RoverModel) -> None:
        self.rovers = RoverJoints(model, num_rovers, rover)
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


def _add_box(body: mujoco.MjsBody, name: str, lo: np.ndarray, hi: np.ndarray, group: int, rgba: tuple) -> None:
    """A static box spanning [lo, hi] (3-D corners) that rover shells collide with."""
    body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=(lo + hi) / 2, size=(hi - lo) / 2,
        group=group, contype=2, conaffinity=2, rgba=rgba,
    )


def build_arena(spec: mujoco.MjSpec, map_size: tuple[float, float], cfg: EnvConfig, cells: tuple[int, int]) -> None:
    """Ground, walls, lights and cameras for a w x h map with its corner at the origin."""
    w, h = map_size
    mj = cfg.mujoco
    spec.modelname = "mjswarm"
    spec.option.timestep = mj.physics_timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{mj.integrator.upper()}")
    spec.stat.extent = max(w, h)
    spec.stat.center = [w / 2, h / 2, 0.0]
    vis = spec.visual
    vis.quality.offsamples = 0  # multisampling would blend segmentation ids at edges
    vis.global_.offwidth = max(640, cells[0] * mj.render_scale)
    vis.global_.offheight = max(480, cells[1] * mj.render_scale)
    vis.map.znear = 0.01
    vis.map.zfar = 4.0
    vis.headlight.ambient = [0.3, 0.3, 0.3]
    vis.headlight.diffuse = [0.3, 0.3, 0.3]
    # No specular light: over an orthographic top view it leaves a white hot spot on the map centre.
    vis.headlight.specular = [0.0, 0.0, 0.0]

    world = spec.worldbody
    spec.add_material(name="ground", rgba=[0.76, 0.6, 0.45, 1], specular=0.0, shininess=0.0)  # no headlight glare
    # Ground: wheels and casters (contype/conaffinity 1) stand on it; shells (2) never touch it.
    # Its priority makes its friction, not the max over both geoms, the one every wheel contact uses.
    # size[2] is only the render grid spacing: a plane drawn as few quads, since a 1 m grid costs a
    # software renderer (llvmpipe) ~50-100 ms a frame; contacts and rays see an infinite plane either way.
    world.add_geom(
        name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, pos=[w / 2, h / 2, 0],
        size=[w / 2 + 5, h / 2 + 5, GROUND_GRID],
        group=GROUND, contype=1, conaffinity=1, material="ground", friction=[mj.ground_friction, 0.005, 0.0001],
        priority=1,
    )
    t, z = mj.wall_thickness, mj.rock_height
    walls = {
        "west": ([-t, -t, 0], [0, h + t, z]),
        "east": ([w, -t, 0], [w + t, h + t, z]),
        "south": ([0, -t, 0], [w, 0, z]),
        "north": ([0, h, 0], [w, h + t, z]),
    }
    for name, (lo, hi) in walls.items():
        _add_box(world, f"wall_{name}", np.array(lo, float), np.array(hi, float), WALL, _WALL_RGBA)
    world.add_light(name="sun", pos=[w / 2, h / 2, 60], dir=[0.2, 0.3, -1],
                    type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, diffuse=[0.5, 0.5, 0.5], specular=[0.0, 0.0, 0.0],
                    castshadow=False)
    # Recording cameras: orthographic top view of the whole map and a perspective overview.
    world.add_camera(name="top", pos=[w / 2, h / 2, _CAMERA_HEIGHT],
                     proj=mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC, fovy=max(w, h))
    world.add_camera(name="overview", pos=[w / 2, -0.35 * h, 0.9 * max(w, h)], fovy=45.0,
                     xyaxes=[1, 0, 0, 0, 0.79, 0.61])
    # Occupancy camera: exactly the map, [0, w] x [0, h] (the render's aspect ratio is w / h).
    world.add_camera(name="occupancy", pos=[w / 2, h / 2, _CAMERA_HEIGHT],
                     proj=mujoco.mjtProjection.mjPROJ_ORTHOGRAPHIC, fovy=h)


def add_rocks(spec: mujoco.MjSpec, rocks: np.ndarray, height: float) -> None:
    """Rocks [K, 4] (xmin, ymin, xmax, ymax) as boxes on the ground."""
    for k, (x0, y0, x1, y1) in enumerate(rocks):
        _add_box(spec.worldbody, f"rock{k}", np.array([x0, y0, 0.0]), np.array([x1, y1, height]), ROCK, _ROCK_RGBA)


def add_targets(spec: mujoco.MjSpec, targets: np.ndarray, radius: float, height: float) -> None:
    """Target markers: cylinders of the detection radius that nothing collides with."""
    for t, (x, y) in enumerate(targets):
        spec.worldbody.add_geom(
            name=f"target{t}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, pos=[x, y, height / 2],
            size=[radius, height / 2, 0], group=TARGET, contype=0, conaffinity=0, rgba=_TARGET_RGBA,
        )


def add_rovers(spec: mujoco.MjSpec, rover: mujoco.MjSpec, starts: np.ndarray) -> None:
    """One rover entity per start position, named rover{i}/..."""
    for i, (x, y) in enumerate(starts):
        frame = spec.worldbody.add_frame(pos=[x, y, 0.0])
        spec.attach(rover.copy(), prefix=f"rover{i}/", frame=frame)


def add_contact_sensors(spec: mujoco.MjSpec, num_rovers: int) -> None:
    """Contact counts per step and rover: shell against the world body (rocks and walls), and
    shell against anything; the difference is its contacts with other rovers' shells."""
    for i in range(num_rovers):
        for name, reftype, refname in (("obstacle", mujoco.mjtObj.mjOBJ_BODY, "world"),
                                       ("shell", mujoco.mjtObj.mjOBJ_UNKNOWN, "")):
            spec.add_sensor(
                name=f"contact/{name}{i}", type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=mujoco.mjtObj.mjOBJ_GEOM,
                objname=f"rover{i}/shell", reftype=reftype, refname=refname,
                intprm=[_FOUND, 0, 1],  # data="found", no reduction, one slot
            )


def build_scene(layout: Layout, cfg: EnvConfig) -> Scene:
    """Compile the MuJoCo scene of ``layout`` for the rover and settings in ``cfg``."""
    spec = mujoco.MjSpec()
    build_arena(spec, layout.map_size, cfg, cfg.grid_cells)
    add_rocks(spec, layout.obstacles, cfg.mujoco.rock_height)
    markers = scenario_type(cfg.scenario).add_to_scene(spec, layout, cfg)
    add_rovers(spec, load_rover(cfg), layout.agents)
    add_contact_sensors(spec, len(layout.agents))
    model = spec.compile()
    index = SceneIndex(model, len(layout.agents), markers, len(layout.obstacles), rover_model(cfg.mujoco.rover))
    _check_beams(model, index, cfg.mujoco.beam_height)
    _check_shells_skip_ground(model, index)
    return Scene(spec, model, index)


def _check_shells_skip_ground(model: mujoco.MjModel, index: SceneIndex) -> None:
    """A shell touching the ground would count as an obstacle contact (both live on the world body)."""
    ground = model.geom("ground").id
    shells = index.rovers.shells
    collide = (model.geom_contype[shells] & model.geom_conaffinity[ground]) | (
        model.geom_contype[ground] & model.geom_conaffinity[shells]
    )
    if collide.any():
        raise ValueError(
            "the rover's 'shell' geom must not collide with the ground (contype/conaffinity bit 1 is the "
            "ground's; shells use bit 2, wheels and casters bit 1)"
        )


def _check_beams(model: mujoco.MjModel, index: SceneIndex, beam_height: float) -> None:
    """The LIDAR plane must cut every rover shell, or rovers would be invisible to rays."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    shells = index.rovers.shells
    z = data.geom_xpos[shells, 2]
    half = model.geom_size[shells, 1]
    if np.any(z - half > beam_height) or np.any(z + half < beam_height):
        raise ValueError(
            f"env.mujoco.beam_height={beam_height} does not cross the rover shells "
            f"(they span z = {float((z - half).min()):.2f} .. {float((z + half).max()):.2f})"
        )
