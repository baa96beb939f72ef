"""The MuJoCo Warp backend of ``SwarmEnv`` (``env.backend: warp``): all E environments as the worlds of one
batched MuJoCo Warp model, built from the same MJCF as the ``mujoco`` backend.

One scene is compiled at the layout generator's capacity (its most rocks and targets); each world's layout is
written into the batch (its rovers placed at rest on a host MjData as ``World.reset`` places them, then copied in):
rocks and markers are static world-body geoms, so their poses live in ``Data.geom_xpos`` per world (MuJoCo Warp
computes static poses once and keeps what is written there) and the rocks' sizes in the batched ``geom_size`` /
``geom_aabb`` / ``geom_rbound``; unused slots and collected markers are parked below the ground, out of every beam
and every contact. Guidance steps set the slide servos' goals (or the diffdrive controller's commands) and step
every world at once; obstacle and rover-rover contact flags come from the scene's contact sensors at every physics
step, as on the ``mujoco`` backend, and each chunk of physics steps replays from a recorded Warp graph
(``warp_graphs``); the LIDAR is three batched ``mjw.rays`` calls through MuJoCo Warp's BVH of the cast geoms (one per
channel, each beam excluding its own rover). The task rules stay in the core.

Supported: both rovers (the diffdrive rover's go-to-goal controller computes its commands over every world at
once before each control period, as ``guidance.update_controllers`` does), on flat ground and on terrain
(``warp_terrain.py``: each world on its own heightfield, the ground-relative LIDAR cast in a flat mirror of the
worlds, or the mast plane in the physics' own worlds from each rover's ground). Not yet: the rendered occupancy
(the raster serves). Checkpoints keep every world's
integration state (``PHYSICS``), so a training on it resumes.

With ``env.device`` a torch device, the core's state lives there too and every hook reads and
writes zero-copy torch views of MuJoCo Warp's arrays (``wp.to_torch``): servo goals, rover positions, contact
flags, hidden markers, the diffdrive controller's commands and the LIDAR never visit the host; only a new
episode's layout comes from it.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from mjswarm.arrays import namespace, to_host, zeros
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import GuidanceOutcome, SwarmEnv
from mjswarm.envs.mujoco.controller import make_controller
from mjswarm.envs.mujoco.env import flat_config
from mjswarm.envs.mujoco.scene import build_scene
from mjswarm.envs.terrain import Terrain, surface_height
from mjswarm.envs.warp_contacts import ContactFlags
from mjswarm.envs.warp_graphs import RecordedChunks
from mjswarm.envs.warp_terrain import FlatMirror, TerrainPool, add_heightfields, zero_terrain
from mjswarm.layout import Layout
from mjswarm.sensing.lidar import beam_directions
from mjswarm.sensing.mujoco_lidar import CHANNEL_GROUPS, MAST_PLANE_GROUPS

PARK_Z = -50.0
"""Height of parked geoms (unused rock slots, collected markers): below the ground, out of beams and contacts."""

PHYSICS = ("time", "qpos", "qvel", "act", "ctrl", "qacc_warmstart")
"""What a checkpoint keeps of each world's MuJoCo Warp data: its integration state."""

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


class _Statics:
    """Host copies of one batch's per-world static arrays (poses in ``data.geom_xpos``, sizes and bounds in the
    model), read once, edited for many worlds, written back once."""

    FIELDS = ("geom_size", "geom_aabb", "geom_rbound")

    def __init__(self, model, data) -> None:
        self.model, self.data = model, data
        self.geom_xpos = data.geom_xpos.numpy()
        self.size, self.aabb, self.rbound = (getattr(model, f).numpy() for f in self.FIELDS)

    def assign(self, wp) -> None:
        self.data.geom_xpos.assign(wp.array(self.geom_xpos, dtype=self.data.geom_xpos.dtype))
        for name, value in zip(self.FIELDS, (self.size, self.aabb, self.rbound), strict=True):
            field = getattr(self.model, name)
            field.assign(wp.array(value, dtype=field.dtype))


class WarpSwarmEnv(SwarmEnv):
    """E worlds of one MuJoCo Warp model behind the batched interface; rules, rewards and metrics in core."""

    backend = "warp"

    def __init__(self, cfg: EnvConfig, autoreset: bool = True) -> None:
        super().__init__(cfg, autoreset)
        self.mj = cfg.mujoco
        self.wp, self.mjw = wp, mjw = _warp()
        e = self.num_envs
        num_targets, num_rocks = self.targets.shape[1], self.obstacles.shape[1]
        capacity = capacity_layout(cfg, num_targets, num_rocks)
        on_terrain = self.mj.world == "terrain"
        batched = {"geom_size": e, "geom_aabb": e, "geom_rbound": e}
        if on_terrain:  # one heightfield per world, each world's ground reading its own (warp_terrain.py)
            scene = build_scene(capacity, cfg, zero_terrain(capacity.map_size, cfg))
            add_heightfields(scene.spec, e)
            scene = dataclasses.replace(scene, model=scene.spec.compile())
            batched["geom_dataid"] = e
        else:
            scene = build_scene(capacity, cfg)
        self.scene, index = scene, scene.index
        self.index = index
        mjm = scene.model
        self.host_model = mjm
        self.model = mjw.put_model(mjm, batch_sizes=batched)
        self.pool = TerrainPool(wp, mjm, self.model, index, cfg) if on_terrain else None
        """Each world's terrain (None: flat ground)."""
        self.mirror = None
        """The flat worlds the ground-relative LIDAR casts in (None: it casts in the physics' own worlds)."""
        self.mast_plane = on_terrain and self.mj.terrain.lidar == "mast_plane"
        """The LIDAR casts in the physics' worlds, heightfield included, from ``beam_height`` above each rover's own
        ground (``_ground``), as the mujoco backend's mast plane does."""
        level = zero_terrain(capacity.map_size, cfg) if on_terrain else None
        self._ground_grid = None if level is None else (level.heights.shape, level.spacing)
        """The terrain grid's (rows, cols) and (dx, dy): every world's, as its heightfield's."""
        if on_terrain and not self.mast_plane:
            flat = build_scene(capacity, flat_config(cfg))
            self.mirror = FlatMirror(wp, mjw, flat.model, flat.index, e)
        self.scratch = mujoco.MjData(mjm)
        """Host data where each world's start state is composed (rovers placed, controller commands) before it is
        written into the batch."""
        # room per world for twice the rovers' contacts at rest (diffdrive wheels and casters; 4 constraint rows
        # each in a pyramidal cone of condim 3) plus rocks and other rovers, four times on terrain (a wheel on a
        # heightfield touches as many triangles as it spans); counted on flat ground, since on a heightfield a
        # wheel that merely touches at rest makes no contact yet
        rest_model, rest_rovers = (mjm, index.rovers) if self.mirror is None else (self.mirror.host_model,
                                                                                     self.mirror.index.rovers)
        at_rest = mujoco.MjData(rest_model)
        rest_rovers.place(at_rest, capacity_layout(cfg, 0, 0).agents, np.zeros(self.num_agents))
        mujoco.mj_forward(rest_model, at_rest)
        rest = at_rest.ncon * (4 if on_terrain else 2)
        # nconmax is per world (MuJoCo Warp pools it: nconmax x E contacts shared by all worlds); njmax bounds each
        self.data = mjw.make_data(mjm, nworld=e, nconmax=rest + 32, njmax=4 * rest + 64)
        self._datas = [self.data] if self.mirror is None else [self.data, self.mirror.data]
        """The batches whose static poses hold the markers: the physics and the LIDAR's mirror."""
        self.rocks, self.markers = index.rocks, index.targets
        self.rock_height = self.mj.rock_height
        self.marker_z = self.mj.marker_height / 2
        """A shown marker's centre height on flat ground (add_targets)."""
        rovers = index.rovers
        self.rover_bodies = rovers.bodies
        self.controller = make_controller(mjm, rovers, self.mj)
        self.goals = zeros((e, self.num_agents, 2), np.float64, self.device)
        """Each world's guidance setpoints [E, N, 2] (the go-to-goal controller's goals)."""
        self._contacts = ContactFlags(self.wp, self.data, index, mjm)
        self._chunks = RecordedChunks(wp, self._physics_steps, self.data.qpos.device, self.mj.graph_capture)
        """Chunks of physics steps, each with its contact fold, replayed from Warp graphs (``warp_graphs``)."""
        self._views = {name: wp.to_torch(getattr(self.data, name))
                       for name in ("ctrl", "act", "xpos", "xmat")}
        """Zero-copy torch views of the batch's arrays the device-resident hooks write and read."""
        physics_device = self._views["xpos"].device
        if self.device is not None:
            import torch

            if torch.device(self.device) != physics_device:
                raise ValueError(f"env.device: {self.device!r} is not where MuJoCo Warp runs here ({physics_device}); "
                                 f"set env.device={physics_device.type!r} or host")
        self._lidar_setup(cfg)

    # ----------------------------------------------------------------- layouts
    def _initialize_episodes(self, env_ids: np.ndarray) -> None:
        """The worlds in ``env_ids`` take their layouts (rocks' poses and sizes, markers, rover starts, servo goals
        at rest): every batched array is read and written back once for all of them, not once per world."""
        if len(env_ids) == 0:
            return
        ids = np.asarray(env_ids, dtype=np.int64)
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[ids] = True
        self.mjw.reset_data(self.model, self.data, reset=self.wp.array(mask, dtype=bool))
        qpos, act, ctrl = self.data.qpos.numpy(), self.data.act.numpy(), self.data.ctrl.numpy()
        mjm, centre = self.host_model, np.array(self.map_size) / 2

        def compose_start(i: int, terrain: Terrain | None) -> None:
            d = self.scratch  # the rovers' rest state, as World.reset composes it on the mujoco backend
            mujoco.mj_resetData(mjm, d)
            rovers = self.index.rovers if terrain is None else TerrainPool.placer(self.index.rovers, terrain)
            start = np.asarray(self.layouts[i].agents, dtype=np.float64)  # what the core's positions hold
            away = start - centre
            rovers.place(d, start, np.arctan2(away[:, 1], away[:, 0]))  # diffdrive: facing outwards
            self.controller.set_goal(d, start)
            qpos[i], act[i], ctrl[i] = d.qpos, d.act, d.ctrl

        self._write_layouts(ids, each_world=compose_start)
        self.goals[ids] = self.positions[ids]
        for name, value in (("qpos", qpos), ("act", act), ("ctrl", ctrl)):
            self._assign(name, value)
        self.mjw.forward(self.model, self.data)  # the positions stay the layout's (float64), not float32 poses

    def _write_layouts(self, env_ids: np.ndarray, hide_collected: bool = False,
                       each_world: Callable[[int, Terrain | None], None] | None = None) -> None:
        """Write the rocks (poses and sizes) and markers of each world in ``env_ids`` from its layout, in the
        physics and in the LIDAR's mirror; markers of collected targets parked too where ``hide_collected`` (a
        restored state's). On terrain each world's terrain goes into its heightfield and its static geoms stand
        on it; ``each_world(i, terrain)`` then sees it (None: flat ground), one world's terrain at a time."""
        batches = [_Statics(self.model, self.data)]
        if self.mirror is not None:
            batches.append(_Statics(self.mirror.model, self.mirror.data))
        for i in env_ids:
            layout = self.layouts[i]
            for batch in batches:
                self._write_flat(batch, i, layout)
            terrain = None
            if self.pool is not None:
                terrain = self.pool.terrain(layout)
                first = batches[0]
                self.pool.write(i, terrain, layout, first.geom_xpos, first.size, first.aabb, first.rbound)
                if self.mast_plane:
                    self._ground[i] = self._ground.new_tensor(terrain.heights)
            if each_world is not None:
                each_world(int(i), terrain)
            if hide_collected:
                t = len(layout.targets)
                hidden = self.markers[:t][~to_host(self.targets_alive[i, :t])]
                for batch in batches:
                    batch.geom_xpos[i, hidden, 2] = PARK_Z
        for batch in batches:
            batch.assign(self.wp)

    def _write_flat(self, batch: _Statics, i: int, layout: Layout) -> None:
        """World ``i``'s rocks and markers on flat ground, into ``batch``; unused slots parked."""
        geom_xpos, size, aabb, rbound = batch.geom_xpos, batch.size, batch.aabb, batch.rbound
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

    # ----------------------------------------------------------------- resume
    def state_dict(self) -> dict:
        """The core's state plus every world's integration state (time, qpos, qvel, act, controls, warm start):
        a resumed run steps on as the uninterrupted one (the layouts rebuild the rocks and markers)."""
        import torch

        state = super().state_dict()
        state["physics"] = {name: torch.from_numpy(getattr(self.data, name).numpy().copy()) for name in PHYSICS}
        return state

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        physics = state.get("physics")
        if not isinstance(physics, dict) or set(physics) != set(PHYSICS):
            raise ValueError("saved environment state holds no MuJoCo Warp physics (time, qpos, qvel, act, ctrl, "
                             "qacc_warmstart of every world)")
        self._write_layouts(np.arange(self.num_envs), hide_collected=True)
        for name in PHYSICS:
            value = physics[name].numpy()
            if value.shape != getattr(self.data, name).shape:
                raise ValueError(f"saved {name} of shape {tuple(value.shape)} does not fit this environment's "
                                 f"{tuple(getattr(self.data, name).shape)}")
            self._assign(name, value)
        self.mjw.kinematics(self.model, self.data)  # the poses a step leaves: the controller reads them first

    def _rover_positions(self) -> np.ndarray:
        """[E, N, 2] rover centres from the body frames (kinematics up to date), float64 in the core's library."""
        if self.device is not None:
            return self._views["xpos"][:, self._bodies_t, :2].double()
        return self.data.xpos.numpy()[:, self.rover_bodies, :2].astype(np.float64)

    def _assign(self, name: str, value: np.ndarray) -> None:
        field = getattr(self.data, name)
        field.assign(self.wp.array(value, dtype=field.dtype))

    def _on_targets_collected(self, collected: np.ndarray) -> None:
        """Park the collected targets' markers, in the physics and in the LIDAR's mirror."""
        if self.device is not None:  # in place, on the device
            import torch

            for xpos in self._marker_views:
                xpos[:, self._markers_t, 2] = torch.where(collected[:, : len(self.markers)], PARK_Z,
                                                          xpos[:, self._markers_t, 2])
            return
        if not collected.any():
            return
        e, t = np.nonzero(collected[:, : len(self.markers)])
        for data in self._datas:
            geom_xpos = data.geom_xpos.numpy()
            geom_xpos[e, self.markers[t], 2] = PARK_Z
            data.geom_xpos.assign(self.wp.array(geom_xpos, dtype=data.geom_xpos.dtype))

    # ----------------------------------------------------------------- motion
    def _apply_guidance(self, actions: np.ndarray) -> GuidanceOutcome:
        """One guidance period of every world, as ``guidance.guide_worlds`` runs it on the mujoco backend: the
        slide servos take their setpoints at once; the go-to-goal controller computes its commands from the poses
        before each control period of physics steps (``env.mujoco.control_substeps``)."""
        ctl, cfg = self.controller, self.mj
        self.goals = self.positions + actions
        rovers = self.index.rovers
        ctrl = None if self.device is not None else self.data.ctrl.numpy()
        if not ctl.needs_updates:  # the slide servos' goals: the setpoints in joint coordinates (SlideController)
            if ctrl is None:  # written on the device
                goals = (self.goals - self._home_t).reshape(self.num_envs, -1)
                self._views["ctrl"][:, self._actuators_t] = goals.to(self._views["ctrl"].dtype)
            else:
                ctrl[:, rovers.actuators] = self.goals - rovers.home[None, :, :2]
                self._assign("ctrl", ctrl)
        chunk = cfg.control_substeps if ctl.needs_updates else cfg.substeps
        contacts = self._contacts
        contacts.clear()
        done = 0
        while done < cfg.substeps:
            if ctl.needs_updates:  # the poses the last physics step started from, as after a mujoco rollout
                self._update_controller(ctrl)
            self._chunks.run(min(chunk, cfg.substeps - done))
            done += chunk
        self.mjw.kinematics(self.model, self.data)  # a step leaves the poses of its last physics step's start
        obstacle, agent, pairs = contacts.read(on_device=self.device is not None)
        return GuidanceOutcome(positions=self._rover_positions(), obstacle_contact=obstacle, agent_contact=agent,
                               agent_pairs=pairs)

    def _physics_steps(self, k: int) -> None:
        """``k`` physics steps of every world, the contacts folded in after each: Warp launches only, so that
        ``RecordedChunks`` can record them."""
        for _ in range(k):
            self.mjw.step(self.model, self.data)
            self._contacts.add_step()

    def _update_controller(self, ctrl: np.ndarray | None) -> None:
        """The go-to-goal commands of every world from its current poses (``guidance.update_controllers``): on the
        host into ``ctrl``, or (None) on the device through the torch views."""
        ctl = self.controller
        if ctrl is None:
            v = self._views
            xpos, xmat = v["xpos"][:, self._bodies_t], v["xmat"][:, self._bodies_t].double()
            yaw = namespace(xmat).atan2(xmat[..., 1, 0], xmat[..., 0, 0])  # RoverJoints.headings
            act = v["act"][:, self._act_t].double() if ctl.ramped else None
            command = ctl.commands(xpos[..., :2].double(), yaw, self.goals, act)
            v["ctrl"][:, self._actuators_t] = command.reshape(self.num_envs, -1).to(v["ctrl"].dtype)
            return
        xpos, xmat = self.data.xpos.numpy()[:, self.rover_bodies], self.data.xmat.numpy()[:, self.rover_bodies]
        xmat = xmat.astype(np.float64)  # float64 math: float32 atan2 differs by an ulp between numpy and torch
        yaw = np.arctan2(xmat[..., 1, 0], xmat[..., 0, 0])  # RoverJoints.headings
        act = self.data.act.numpy()[:, ctl.act] if ctl.ramped else None
        ctrl[:, ctl.actuators] = ctl.commands(xpos[..., :2].astype(np.float64), yaw, self.goals,
                                              None if act is None else act.astype(np.float64))
        self._assign("ctrl", ctrl)

    # ----------------------------------------------------------------- sensing
    def _lidar_setup(self, cfg: EnvConfig) -> None:
        import torch
        from mujoco_warp._src.types import vec6

        wp = self.wp
        n, b = self.num_agents, cfg.lidar_beams
        self._beams = b
        dirs = np.zeros((self.num_envs, n * b, 3))  # mjw.rays takes directions of the origins' shape
        dirs[:, :, :2] = np.tile(beam_directions(b), (n, 1))
        self._vec = wp.array(dirs, dtype=wp.vec3)
        # the beams' origins, written on the device from the rover poses before every scan (no host upload)
        self._pnt = wp.zeros((self.num_envs, n * b), dtype=wp.vec3)
        self._pnt_t = wp.to_torch(self._pnt)  # [E, N * B, 3]
        self._pnt_t[..., 2] = self.mj.beam_height
        device = self._pnt_t.device
        self._bodies_t = torch.as_tensor(self.rover_bodies, device=device)
        self._markers_t = torch.as_tensor(self.markers, device=device)
        rovers = self.index.rovers
        self._actuators_t = torch.as_tensor(np.asarray(rovers.actuators).ravel(), device=device)
        self._home_t = torch.as_tensor(rovers.home[None, :, :2], dtype=torch.float64, device=device)
        ctl = self.controller
        self._act_t = torch.as_tensor(ctl.act, device=device) if getattr(ctl, "ramped", False) else None
        self._marker_views = [wp.to_torch(data.geom_xpos) for data in self._datas]
        """Where collected markers are parked: the physics' static poses and the mirror's."""
        self._groups = [vec6(*[int(v) for v in g]) for g in (MAST_PLANE_GROUPS if self.mast_plane else CHANNEL_GROUPS)]
        self._ground = None
        """Each world's terrain heights [E, rows, cols] (float64, where the physics runs), under the mast plane."""
        if self.mast_plane:
            self._ground = torch.zeros((self.num_envs, *self._ground_grid[0]), dtype=torch.float64, device=device)
        cast_in = self.index if self.mirror is None else self.mirror.index
        self._bvh = None
        """MuJoCo Warp's bounding-volume hierarchy of every world's cast geoms (a render context without cameras),
        refit before each scan: the same distances as the brute-force cast over all geoms, at a fraction of its
        cost. Not under the mast plane, whose heightfields (written per world) the hierarchy would not see."""
        if not self.mast_plane:
            host = self.host_model if self.mirror is None else self.mirror.host_model
            groups = sorted({int(g) for mask in CHANNEL_GROUPS for g in np.flatnonzero(mask)})
            self._bvh = self.mjw.create_render_context(host, nworld=self.num_envs, cam_active=[], render_rgb=False,
                                                       render_depth=False, render_seg=False, use_textures=False,
                                                       enabled_geom_groups=groups)
        self._exclude = [wp.array(np.repeat(cast_in.rovers.bodies, b).astype(np.int32), dtype=int),
                         wp.array(np.full(n * b, -1, dtype=np.int32), dtype=int)]
        self._dist = wp.zeros((self.num_envs, n * b), dtype=float)
        self._geomid = wp.zeros((self.num_envs, n * b), dtype=int)
        self._normal = wp.zeros((self.num_envs, n * b), dtype=wp.vec3)

    def _scan_lidar(self) -> np.ndarray:
        """[E, N, 3, B] hit distances per channel (inf: nothing in range) from the rovers' poses (kinematics up to
        date): the origins and the distances stay on the device, one transfer brings the scan to the host."""
        import torch

        n, b = self.num_agents, self._beams
        xy = self._views["xpos"][:, self._bodies_t, :2]
        self._pnt_t[..., :2] = xy.repeat_interleave(b, dim=1)
        if self._ground is not None:  # the mast plane: beam_height above the ground under each rover
            under = surface_height(self._ground, self._ground_grid[1], xy.double())
            self._pnt_t[..., 2] = (self.mj.beam_height + under).repeat_interleave(b, dim=1).to(self._pnt_t.dtype)
        model, data = self.model, self.data
        if self.mirror is not None:  # the ground-relative LIDAR: the flat world at the same x, y and headings
            xmat = self._views["xmat"][:, self._bodies_t]
            self.mirror.pose(xy.double(), torch.atan2(xmat[..., 1, 0], xmat[..., 0, 0]).double())  # headings
            model, data = self.mirror.model, self.mirror.data
        if self._bvh is not None:
            self.mjw.refit_bvh(model, data, self._bvh)
        dist = torch.empty((self.num_envs, 3, n * b), dtype=self._pnt_t.dtype, device=self._pnt_t.device)
        view = self.wp.to_torch(self._dist)
        for c, groups in enumerate(self._groups):
            exclude = self._exclude[0] if c == 0 else self._exclude[1]
            self.mjw.rays(model, data, self._pnt, self._vec, groups, True, exclude, self._dist,
                          self._geomid, self._normal, self._bvh)
            dist[:, c] = view
        hit = (dist >= 0) & (dist <= self.cfg.lidar_range)
        dist = torch.where(hit, dist, torch.inf).reshape(self.num_envs, 3, n, b).transpose(1, 2)
        if self.device is not None:
            return dist.double()
        return dist.cpu().numpy().astype(np.float64)
