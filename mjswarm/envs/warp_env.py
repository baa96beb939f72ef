"""The MuJoCo Warp backend of ``SwarmEnv`` (``env.backend: warp``): all E environments as the worlds of one
batched MuJoCo Warp model, built from the same MJCF as the ``mujoco`` backend.

One scene is compiled at the layout generator's capacity (its most rocks and targets); each world's layout
is written into the batch: rocks and markers are static world-body geoms, so their poses live in
``Data.geom_xpos`` per world (MuJoCo Warp computes static poses once and keeps what is written there) and the
rocks' sizes in the batched ``geom_size`` / ``geom_aabb`` / ``geom_rbound``; unused slots and collected markers
are parked below the ground, out of every beam and every contact. Guidance steps set the slide servos' goals and
step every world at once; contact flags come from the scene's contact sensors; the LIDAR is three batched
``mjw.rays`` calls (one per channel, each beam excluding its own rover). The task rules stay in the core.

Supported: the slide rover on flat ground. Not yet: diffdrive, terrain, the rendered occupancy (the raster
serves), resume of the physics state.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import GuidanceOutcome, SwarmEnv
from mjswarm.envs.mujoco.scene import build_scene
from mjswarm.layout import Layout
from mjswarm.sensing.lidar import beam_directions
from mjswarm.sensing.mujoco_lidar import CHANNEL_GROUPS

PARK_Z = -50.0
"""Height of parked geoms (unused rock slots, collected markers): below the ground, out of beams and contacts."""

CACHE = Path(os.environ.get("MJSWARM_WARP_CACHE", Path.home() / ".cache" / "mjswarm" / "warp"))
"""Where Warp keeps its compiled kernels (the first step compiles for ~1-2 min on a CPU, later runs load them)."""


def _warp() -> tuple:
    import warp as wp

    wp.config.kernel_cache_dir = str(CACHE)  # read when Warp initialises: before mujoco_warp is imported
    wp.config.quiet = True  # no banner
    wp.config.log_level = wp.LOG_WARNING  # no line per kernel module loaded
    import mujoco_warp as mjw

    return wp, mjw


def capacity_layout(cfg: EnvConfig, num_targets: int, num_rocks: int) -> Layout:
    """A layout with every slot the batch needs: rovers on a row, rock and target slots spread over the map
    (their poses are replaced per world; only the slot counts and the rovers' body frames matter)."""
    w, h = cfg.layout.map_size
    n = cfg.num_agents
    agents = np.stack([np.linspace(0.2 * w, 0.8 * w, n), np.full(n, 0.5 * h)], axis=1)
    targets = np.stack([np.linspace(0.1 * w, 0.9 * w, num_targets), np.full(num_targets, 0.9 * h)], axis=1)
    xs = np.linspace(0.1 * w, 0.9 * w, max(num_rocks, 1))[:num_rocks]
    rocks = np.stack([xs - 0.5, np.full(num_rocks, 0.1 * h), xs + 0.5, np.full(num_rocks, 0.1 * h + 1.0)], axis=1)
    return Layout((w, h), agents, targets, rocks)


class WarpSwarmEnv(SwarmEnv):
    """E worlds of one MuJoCo Warp model behind the batched interface; rules, rewards and metrics in core."""

    backend = "warp"
    resumable = False

    def __init__(self, cfg: EnvConfig, autoreset: bool = True) -> None:
        super().__init__(cfg, autoreset)
        self.mj = cfg.mujoco
        if self.mj.rover != "slide" or self.mj.world != "flat":
            raise ValueError("env.backend=warp supports env.mujoco.rover=slide on env.mujoco.world=flat so far")
        self.wp, self.mjw = wp, mjw = _warp()
        e = self.num_envs
        num_targets, num_rocks = self.targets.shape[1], self.obstacles.shape[1]
        scene = build_scene(capacity_layout(cfg, num_targets, num_rocks), cfg)
        self.scene, index = scene, scene.index
        self.index = index
        mjm = scene.model
        self.host_model = mjm
        self.model = mjw.put_model(mjm, batch_sizes={"geom_size": e, "geom_aabb": e, "geom_rbound": e})
        self.data = mjw.make_data(mjm, nworld=e, nconmax=64 * e, njmax=64)
        self.rocks, self.markers = index.rocks, index.targets
        self.rock_height = self.mj.rock_height
        self.marker_z = float(mjm.geom_pos[self.markers[0], 2]) if len(self.markers) else 0.0
        rovers = index.rovers
        self.home = rovers.home[:, :2].copy()
        self.qpos_x, self.qpos_y = rovers.qpos, rovers.qpos + 1
        self._servo_x, self._servo_y = rovers.actuators[:, 0], rovers.actuators[:, 1]
        self.obstacle_sensors, self.shell_sensors = index.obstacle_sensors, index.shell_sensors
        self._lidar_setup(cfg)

    # ----------------------------------------------------------------- layouts
    def _initialize_episodes(self, env_ids: np.ndarray) -> None:
        """The worlds in ``env_ids`` take their layouts (rocks' poses and sizes, markers, rover starts, servo goals
        at rest): every batched array is read and written back once for all of them, not once per world."""
        if len(env_ids) == 0:
            return
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[env_ids] = True
        self.mjw.reset_data(self.model, self.data, reset=self.wp.array(mask, dtype=bool))
        geom_xpos, qpos, ctrl = self.data.geom_xpos.numpy(), self.data.qpos.numpy(), self.data.ctrl.numpy()
        size, aabb, rbound = (getattr(self.model, f).numpy() for f in ("geom_size", "geom_aabb", "geom_rbound"))
        for i in np.asarray(env_ids, dtype=np.int64):
            layout = self.layouts[i]
            geom_xpos[i, self.rocks, 2] = PARK_Z
            k = len(layout.obstacles)
            if k:
                r, g = layout.obstacles, self.rocks[:k]
                half = np.stack([(r[:, 2] - r[:, 0]) / 2, (r[:, 3] - r[:, 1]) / 2,
                                 np.full(k, self.rock_height / 2)], axis=1)
                geom_xpos[i, g] = np.stack([(r[:, 0] + r[:, 2]) / 2, (r[:, 1] + r[:, 3]) / 2, half[:, 2]], axis=1)
                size[i, g], aabb[i, g, 1], rbound[i, g] = half, half, np.linalg.norm(half, axis=1)
            t = len(layout.targets)
            geom_xpos[i, self.markers, 2] = PARK_Z
            if t:
                geom_xpos[i, self.markers[:t], :2] = layout.targets
                geom_xpos[i, self.markers[:t], 2] = self.marker_z
            q = self.positions[i] - self.home
            qpos[i, self.qpos_x], qpos[i, self.qpos_y] = q[:, 0], q[:, 1]
            ctrl[i] = 0.0
            ctrl[i, self._servo_x], ctrl[i, self._servo_y] = q[:, 0], q[:, 1]
        for name, value in (("geom_xpos", geom_xpos), ("qpos", qpos), ("ctrl", ctrl)):
            self._assign(name, value)
        for name, value in (("geom_size", size), ("geom_aabb", aabb), ("geom_rbound", rbound)):
            field = getattr(self.model, name)
            field.assign(self.wp.array(value, dtype=field.dtype))
        self.mjw.forward(self.model, self.data)

    def _assign(self, name: str, value: np.ndarray) -> None:
        field = getattr(self.data, name)
        field.assign(self.wp.array(value, dtype=field.dtype))

    def _on_targets_collected(self, collected: np.ndarray) -> None:
        if not collected.any():
            return
        geom_xpos = self.data.geom_xpos.numpy()
        e, t = np.nonzero(collected[:, : len(self.markers)])
        geom_xpos[e, self.markers[t], 2] = PARK_Z
        self._assign("geom_xpos", geom_xpos)

    # ----------------------------------------------------------------- motion
    def _apply_guidance(self, actions: np.ndarray) -> GuidanceOutcome:
        goals = self.positions + actions - self.home[None]
        ctrl = self.data.ctrl.numpy()
        ctrl[:, self._servo_x], ctrl[:, self._servo_y] = goals[..., 0], goals[..., 1]
        self._assign("ctrl", ctrl)
        obstacle = np.zeros((self.num_envs, self.num_agents), dtype=bool)
        for _ in range(self.mj.substeps):
            self.mjw.step(self.model, self.data)
            obstacle |= self.data.sensordata.numpy()[:, self.obstacle_sensors] > 0
        qpos = self.data.qpos.numpy()
        positions = np.stack([qpos[:, self.qpos_x], qpos[:, self.qpos_y]], axis=-1) + self.home[None]
        # rover-rover contacts: the core's centre-distance rule (the contact list per pair is not read yet)
        return GuidanceOutcome(positions=positions.astype(np.float64), obstacle_contact=obstacle)

    # ----------------------------------------------------------------- sensing
    def _lidar_setup(self, cfg: EnvConfig) -> None:
        wp = self.wp
        from mujoco_warp._src.types import vec6

        n, b = self.num_agents, cfg.lidar_beams
        self._beams = b
        dirs = np.zeros((self.num_envs, n * b, 3))  # mjw.rays takes directions of the origins' shape
        dirs[:, :, :2] = np.tile(beam_directions(b), (n, 1))
        self._vec = wp.array(dirs, dtype=wp.vec3)
        self._pnt_host = np.zeros((self.num_envs, n * b, 3))
        self._pnt_host[..., 2] = self.mj.beam_height
        self._groups = [vec6(*[int(v) for v in g]) for g in CHANNEL_GROUPS]
        rover_bodies = self.index.rovers.bodies
        self._exclude = [wp.array(np.repeat(rover_bodies, b).astype(np.int32), dtype=int),
                         wp.array(np.full(n * b, -1, dtype=np.int32), dtype=int)]
        self._dist = wp.zeros((self.num_envs, n * b), dtype=float)
        self._geomid = wp.zeros((self.num_envs, n * b), dtype=int)
        self._normal = wp.zeros((self.num_envs, n * b), dtype=wp.vec3)

    def _scan_lidar(self) -> np.ndarray:
        wp, mjw = self.wp, self.mjw
        n, b = self.num_agents, self._beams
        mjw.kinematics(self.model, self.data)  # step leaves the poses of its last substep's start
        self._pnt_host[..., :2] = np.repeat(self.positions, b, axis=1)
        pnt = wp.array(self._pnt_host, dtype=wp.vec3)
        out = np.empty((self.num_envs, n, 3, b))
        for c, groups in enumerate(self._groups):
            exclude = self._exclude[0] if c == 0 else self._exclude[1]
            mjw.rays(self.model, self.data, pnt, self._vec, groups, True, exclude, self._dist, self._geomid,
                     self._normal)
            d = self._dist.numpy().reshape(self.num_envs, n, b)
            out[:, :, c] = np.where((d >= 0) & (d <= self.cfg.lidar_range), d, np.inf)
        return out
