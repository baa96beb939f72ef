"""The MuJoCo backend of ``SwarmEnv``: one MjModel + MjData per environment.

Models are compiled from each environment's layout and reused while the layout stays the
same (fixed mode: one compile, then every reset only resets MjData and the marker groups).
A new layout (rich mode) compiles a new model: ~5 ms for 140 targets and 15 rocks, under 2%
of a 100-step episode, and it keeps MuJoCo's derived data (bounding volumes, AABBs, extents)
exact, which editing geoms of a slot model in place would not.

On ``env.mujoco.world=terrain`` each layout also gets its terrain (~15 ms to generate, compiled into
the model) and, for the ground-relative LIDAR, the flat scene of the same layout to cast in.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import GuidanceOutcome, SwarmEnv
from mjswarm.envs.mujoco.guidance import GuidanceReports, guide_worlds
from mjswarm.envs.mujoco.scene import Scene, build_scene
from mjswarm.envs.mujoco.world import World
from mjswarm.layout import Layout
from mjswarm.native_team import SERIAL, NativeTeam
from mjswarm.sensing.mujoco_lidar import OBSTACLES_CHANNEL, ROVERS_CHANNEL, Cast, CastRows, RayLidar
from mjswarm.sensing.mujoco_occupancy import OccupancyRenderer


def layout_key(layout: Layout, terrain: bool = False) -> tuple:
    """What the compiled model depends on: on flat ground rover starts only set the state; a terrain is
    drawn from the whole layout and levelled around the starts."""
    key = (layout.map_size, len(layout.agents), layout.targets.tobytes(), layout.obstacles.tobytes())
    return (*key, layout.agents.tobytes()) if terrain else key


def flat_config(cfg: EnvConfig) -> EnvConfig:
    """``cfg`` on flat ground (the terrain world's LIDAR mirror)."""
    return dataclasses.replace(cfg, mujoco=dataclasses.replace(cfg.mujoco, world="flat"))


class MujocoSwarmEnv(SwarmEnv):
    """E MuJoCo worlds behind the batched interface; rules, rewards and metrics stay in core."""

    backend = "mujoco"

    def __init__(self, cfg: EnvConfig, autoreset: bool = True) -> None:
        super().__init__(cfg, autoreset)
        self.mj = cfg.mujoco
        self.worlds: list[World | None] = [None] * self.num_envs
        self.on_terrain = self.mj.world == "terrain"
        self.mirrored = self.on_terrain and self.mj.terrain.lidar == "ground_relative"
        """The LIDAR casts in a flat mirror of each terrain scene."""
        self.lidar = RayLidar(cfg.lidar_beams, cfg.lidar_range, self.mj.beam_height,
                              ground_hits=self.on_terrain and not self.mirrored)
        self._scenes: dict[tuple, Scene] = {}
        self._cast_rows: CastRows | None = None
        """Where each world's LIDAR casts (``RayLidar.rows``), kept while no world is replaced."""
        self._renderer: OccupancyRenderer | None = None
        self._team = NativeTeam(self.mj.workers) if self.mj.workers > 1 and self.num_envs > 1 else SERIAL
        """The physics threads: this one and ``workers - 1`` helpers, which share out the native loops (physics
        chunks, casts) world by world; the step's Python stays on this thread (``mjswarm.native_team``)."""
        self._early_scan: tuple[np.ndarray, Cast] | None = None
        """The scan ``_apply_guidance`` began (from these positions), for ``_scan_lidar`` to finish."""
        # Hiding collected markers changes the marker channel's model; mast_plane's obstacle channel casts in the
        # scene, whose markers hide too: only the rover channel is left alone there.
        full_scene = self.on_terrain and not self.mirrored
        self._early_channels = (ROVERS_CHANNEL,) if full_scene else (ROVERS_CHANNEL, OBSTACLES_CHANNEL)
        self.last_unstable_reasons: list[str] = [""] * self.num_envs
        """Why each environment was last reset for unstable physics ('' if never)."""

    # ----------------------------------------------------------------- worlds
    def _scene_for(self, layout: Layout) -> Scene:
        key = layout_key(layout, self.on_terrain)
        scene = self._scenes.get(key)
        if scene is None:
            scene = build_scene(layout, self.cfg)
            if self.mirrored:
                scene.mirror = build_scene(layout, flat_config(self.cfg))
            if len(self._scenes) >= 2 * self.num_envs:  # rich layouts never repeat: keep the cache small
                self._scenes.pop(next(iter(self._scenes)))
            self._scenes[key] = scene
        return scene

    def _world_for(self, i: int, layout: Layout) -> World:
        world = self.worlds[i]
        key = layout_key(layout, self.on_terrain)
        if world is None or world.key != key:
            scene = self._scene_for(layout)
            # Each world hides its own collected markers: it needs its own copy of the model.
            world = World(scene.private_copy(), self.mj, key, map_size=self.map_size)
            self.worlds[i] = world
            self._cast_rows = None
        return world

    def _initialize_episodes(self, env_ids: np.ndarray) -> None:
        centre = np.array(self.map_size) / 2
        for i in env_ids:
            i = int(i)
            world = self._world_for(i, self.layouts[i])
            pos = self.positions[i]
            away = pos - centre
            yaw = np.arctan2(away[:, 1], away[:, 0])  # diffdrive rovers start facing outwards
            world.reset(pos, yaw)
            self.positions[i] = world.positions()

    # ----------------------------------------------------------------- resume
    def state_dict(self) -> dict:
        """The core's state plus every world's integration state: a resumed run steps on bit for bit."""
        import torch

        state = super().state_dict()
        state["physics"] = [torch.from_numpy(w.get_state()) for w in self.worlds]
        return state

    def load_state_dict(self, state: dict) -> None:
        super().load_state_dict(state)
        physics = state.get("physics")
        if physics is None or len(physics) != self.num_envs:
            raise ValueError("saved environment state holds no MuJoCo physics for every environment")
        for i, layout in enumerate(self.layouts):
            world = self._world_for(i, layout)  # the layout's model (compiled again if needed)
            world.reset(self.positions[i], np.zeros(self.num_agents))
            world.hide_targets(~self.targets_alive[i, : len(world.index.targets)])
            world.set_state(physics[i].numpy())

    def _on_targets_collected(self, collected: np.ndarray) -> None:
        for i in np.flatnonzero(collected.any(axis=1)):
            world = self.worlds[i]
            n_t = len(world.index.targets)
            world.hide_targets(collected[i, :n_t])

    # ----------------------------------------------------------------- motion
    def _apply_guidance(self, actions: np.ndarray) -> GuidanceOutcome:
        outcome = self._collect(guide_worlds(self.worlds, self.positions + actions, self._team))
        if self._team.workers > 1:
            # The channels that collecting targets leaves alone are cast on the helpers while this thread runs
            # the task rules; ``_scan_lidar`` joins them. Where the rovers stand once the core has taken the step:
            positions = np.where(outcome.unstable[:, None, None], self.positions, outcome.positions)
            self._early_scan = positions, self._start_scan(positions, self._early_channels)
        return outcome

    def _collect(self, reports: GuidanceReports) -> GuidanceOutcome:
        for i in np.flatnonzero(reports.unstable):
            self.last_unstable_reasons[i] = reports.reasons[i]
            if not self.autoreset:
                # core keeps the previous positions; put the physics back there too.
                world = self.worlds[i]
                world.reset(self.positions[i], np.zeros(self.num_agents))
                world.hide_targets(~self.targets_alive[i, : len(world.index.targets)])
        return GuidanceOutcome(positions=reports.positions, obstacle_contact=reports.obstacle_contact,
                               agent_contact=reports.agent_contact, agent_pairs=reports.agent_pairs,
                               unstable=reports.unstable)

    # ----------------------------------------------------------------- sensing
    def _scan_lidar(self) -> np.ndarray:
        """[E, N, 3, B]: the scan begun after the guidance step (its channels cast meanwhile) finished, or a new
        one (also when the rovers moved since)."""
        early, self._early_scan = self._early_scan, None
        if early is not None:
            positions, cast = early
            scan = cast.finish()
            if np.array_equal(positions, self.positions):
                return scan
        return self._start_scan(self.positions).finish()

    def _start_scan(self, positions: np.ndarray, channels: tuple[int, ...] | None = None) -> Cast:
        """Every world posed (on terrain: the mirror at its rovers, or the ground under them), then the casts of
        ``channels`` (None: all) begun in one native loop on the physics threads."""
        ground = None
        if self.on_terrain:
            views = [w.lidar_view(p) for w, p in zip(self.worlds, positions, strict=True)]
            ground = None if self.mirrored else np.stack([v.ground for v in views])
        if self._cast_rows is None:  # where each world casts: the same until a world is replaced
            self._cast_rows = self.lidar.rows([w.lidar_channels() for w in self.worlds], self.num_agents)
        return self.lidar.start(self._cast_rows, positions, ground, self._team, channels)

    def _observe_grid(self) -> np.ndarray:
        if self.cfg.occupancy_mode == "raster":
            return super()._observe_grid()
        renderer = self._occupancy_renderer()
        grids = []
        for w in self.worlds:
            if w.targets_grid is None:
                w.targets_grid = renderer.render_targets(w.model, w.data, w.index)
            grids.append(renderer.render(w.model, w.data, w.index, targets=w.targets_grid))
        return np.stack(grids)

    def _occupancy_renderer(self) -> OccupancyRenderer:
        if self._renderer is None:
            world = self.worlds[0]
            t, k = self.targets.shape[1], self.obstacles.shape[1]
            max_geom = 4 * (world.model.ngeom + t + k + 16 * self.num_agents) + 64  # discs drawn 4x
            self._renderer = OccupancyRenderer(
                world.model, self.map_size, self.cfg.grid_cells, self.mj.render_scale, max_geom=max_geom
            )
        return self._renderer

    def close(self) -> None:
        self._early_scan = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._team.close()
