"""One environment's physics: a compiled scene, its MjData, the controller and the guidance step.

A guidance step sets the controller goal, runs ``substeps`` physics steps, and reads every
step's contact sensors (rover shell against shell, rock or wall). Physics health is checked at every
physics step of the guidance step (each chunk of steps records its states): a non-finite state, a rover
faster than ``runaway_speed``, outside the map or below the ground; and at its end: new MuJoCo
warnings and a tipped-over rover. Any of these marks the world unstable.

On terrain "below the ground" means the rover's body frame (the diffdrive axle, the slide rover's
centre, normally 0.3-0.35 m up) lies under the heightfield's surface at its x, y: fallen through, not
resting on a slope. "Tipped over" is the chassis' up axis more than 60 degrees from vertical: the
steepest default hillsides and crater walls (~15-20 degrees) stay far from it, and a rover on its
side or back cannot right itself, so its environment is reset and counted in ``physics_resets`` like
diverged physics (the slide rover cannot tip: it has no rotational freedom).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjswarm.envs.mujoco.controller import make_controller
from mjswarm.envs.mujoco.guidance import GuidanceReport, guide_worlds
from mjswarm.envs.mujoco.native_steps import STATE, Screen, handles
from mjswarm.envs.mujoco.ray_scene import RayData
from mjswarm.envs.mujoco.rover import RoverJoints
from mjswarm.envs.mujoco.scene import Scene
from mjswarm.envs.mujoco_config import MujocoConfig
from mjswarm.envs.terrain import Terrain
from mjswarm.sensing.mujoco_lidar import RayChannel
from mjswarm.sensing.scene_index import HIDDEN, TARGET, SceneIndex

_RESUME = mujoco.mjtState.mjSTATE_INTEGRATION
"""What a checkpoint keeps of a world: the full integration state, warm start included."""


@dataclass
class LidarView:
    """What one environment's LIDAR casts in: per channel a model (``ray_scene.py``), the ground under each rover
    that the beams start ``beam_height`` above (None: z = 0), and the pose row by which the casts pose the rover
    channel first (``native_rays.POSE``)."""

    channels: list[RayChannel]
    pose: np.ndarray | None = None
    ground: np.ndarray | None = None


def _show_targets(model: mujoco.MjModel, index: SceneIndex) -> None:
    model.geom_group[index.targets] = TARGET
    model.geom_rgba[index.targets] = index.target_rgba


def _hide_targets(model: mujoco.MjModel, index: SceneIndex, which: np.ndarray) -> None:
    geoms = index.targets[which]
    model.geom_group[geoms] = HIDDEN
    model.geom_rgba[geoms, 3] = 0.0


def _screen(model: mujoco.MjModel, rovers: RoverJoints, cfg: MujocoConfig, map_size: tuple[float, float] | None,
            terrain: Terrain | None) -> Screen:
    """The health screens' view of ``World._fault`` and ``World._health`` for these rovers and this world."""
    w, h = map_size if map_size is not None else (np.inf, np.inf)
    (rows, cols), (dx, dy) = ((0, 0), (1.0, 1.0)) if terrain is None else (terrain.heights.shape, terrain.spacing)
    return Screen(qpos=rovers.qpos.astype(np.int64), dof=rovers.dof.astype(np.int64),
                  bodies=rovers.bodies.astype(np.int64), nq=int(model.nq),
                  nv=int(model.nv), free=bool(rovers.free), z_from=1 if rovers.free else 2 if rovers.vertical else 0,
                  runaway=float(cfg.runaway_speed), on_map=map_size is not None, width=float(w), height=float(h),
                  rows=int(rows), cols=int(cols), dx=float(dx), dy=float(dy))


class World:
    """A scene plus its simulation state; owns no task logic."""

    def __init__(self, scene: Scene, cfg: MujocoConfig, key: tuple | None = None,
                 map_size: tuple[float, float] | None = None) -> None:
        self.scene = scene
        self.map_size = map_size
        """Rover centres must stay inside [0, w] x [0, h] (None: not checked)."""
        self.model = scene.model
        self.index = scene.index
        self.terrain = scene.terrain
        """The heightfield's heights (None: flat ground at z = 0)."""
        self.mirror = scene.mirror
        """The flat scene the ground-relative LIDAR casts in (None: cast in this scene)."""
        self._mirror_data = None if self.mirror is None else mujoco.MjData(self.mirror.model)
        self.key = key
        self.cfg = cfg
        self.data = mujoco.MjData(self.model)
        cast_in = scene if scene.mirror is None else scene.mirror
        self.rays = RayData(cast_in.rays)
        """Where the LIDAR casts: the ray scene of this scene, or of the flat mirror."""
        self.controller = make_controller(self.model, self.index.rovers, cfg)
        self.targets_grid: np.ndarray | None = None
        """Cached rendered target layer; None when markers changed since it was drawn."""
        m = self.model
        # The slide servos hold their setpoint: a whole guidance period is one open-loop chunk of steps.
        # The go-to-goal controller closes the loop every control period.
        self._chunk = cfg.control_substeps if self.controller.needs_updates else cfg.substeps
        heights = None if self.terrain is None else np.ascontiguousarray(self.terrain.heights, dtype=np.float64)
        self._heights = heights  # the handles point into it
        self.handles = handles(m, self.data, self.index.rovers.home, heights)
        """The addresses the batched physics steps work on (``native_steps.step_worlds``)."""
        self.nstate = mujoco.mj_stateSize(m, STATE)
        """The size of a recorded physics state (``native_steps.STATE``; the binding call costs ~30 us)."""
        self.screen = _screen(m, self.index.rovers, cfg, map_size, self.terrain)
        """What the health screens of the batched physics steps check (``native_steps.Screen``)."""
        self._scratch = mujoco.MjData(m)
        self.pair_handles = np.array([m._address, self._scratch._address], dtype=np.int64)
        """The model and a scratch MjData (never stepped) where ``native_steps.add_touching_pairs`` poses the
        steps with three or more touching rovers."""

    def reset(self, positions: np.ndarray, yaw: np.ndarray) -> None:
        """Rest state with rovers at ``positions`` and every target marker visible."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        _show_targets(m, self.index)
        if self.mirror is not None:
            _show_targets(self.mirror.model, self.mirror.index)
        self.rays.rays.show_targets()
        self.targets_grid = None
        self.index.rovers.place(d, positions, yaw)
        self.controller.set_goal(d, positions)
        mujoco.mj_forward(m, d)

    def hide_targets(self, which: np.ndarray) -> None:
        """Collected markers leave the sensed groups (rays, segmentation) and turn invisible."""
        _hide_targets(self.model, self.index, which)
        if self.mirror is not None:
            _hide_targets(self.mirror.model, self.mirror.index, which)
        self.rays.rays.hide_targets(which, HIDDEN)
        self.targets_grid = None

    def lidar_view(self, positions: np.ndarray) -> LidarView:
        """Where the LIDAR of rovers at ``positions`` [N, 2] casts (kinematics up to date). Flat ground: this
        scene's ray scene. Terrain, ground_relative: the flat mirror's, with its rovers put at the same x, y and
        heading, so the heightfield is absent and every rover, marker and rock reads as it would on flat ground.
        Terrain, mast_plane: this scene's, beams from ``beam_height`` above each rover's ground."""
        if self.mirror is not None:
            self.mirror.index.rovers.place(self._mirror_data, positions, self.index.rovers.headings(self.data))
            mujoco.mj_kinematics(self.mirror.model, self._mirror_data)
        ground = None if self.terrain is None or self.mirror is not None else self.terrain.height_at(positions)
        return LidarView(*self.lidar_channels(), ground=ground)

    def lidar_channels(self) -> tuple[list[RayChannel], np.ndarray]:
        """The channels the LIDAR casts in and the pose row of the rover channel (``RayData.view``): the same from
        step to step for as long as this world lives (``lidar_view`` poses the mirror's rovers)."""
        if self.mirror is not None:
            return self.rays.view(self.mirror.model, self._mirror_data, self.mirror.index.rovers.bodies)
        return self.rays.view(self.model, self.data, self.index.rovers.bodies)

    def positions(self) -> np.ndarray:
        return self.index.rovers.positions(self.data)

    def get_state(self) -> np.ndarray:
        """Everything the next guidance step depends on: MuJoCo's integration state (time, qpos, qvel, act,
        controls, warm start, ...); the controller's goal is set anew by every step."""
        state = np.empty(mujoco.mj_stateSize(self.model, _RESUME))
        mujoco.mj_getState(self.model, self.data, state, _RESUME)
        return state

    def set_state(self, state: np.ndarray) -> None:
        """Restore ``get_state``'s output; positions and rays read the same kinematics as after a step."""
        if state.shape != (mujoco.mj_stateSize(self.model, _RESUME),):
            raise ValueError(f"physics state of size {state.shape} does not fit this world")
        mujoco.mj_setState(self.model, self.data, state, _RESUME)
        mujoco.mj_kinematics(self.model, self.data)

    def guide(self, setpoints: np.ndarray) -> GuidanceReport:
        """Drive towards ``setpoints`` [N, 2] for one guidance period (``guide_worlds`` of this world)."""
        return guide_worlds([self], setpoints[None])[0]

    def _fault(self, states: np.ndarray) -> str:
        """Why the states after each physics step [T, nstate] are diverged physics ('' if they are not)."""
        if not np.isfinite(states).all():
            return "non-finite state"
        xy, z, speed = self.index.rovers.poses_in(states, self.model.nq)
        if speed.max(initial=0.0) > self.cfg.runaway_speed:
            return f"runaway rover at {speed.max():.1f} m/s"
        if self.map_size is not None:
            w, h = self.map_size
            outside = (xy[..., 0] < 0) | (xy[..., 0] > w) | (xy[..., 1] < 0) | (xy[..., 1] > h)
            if outside.any():
                t, i = np.argwhere(outside)[0]
                return f"rover {i} left the map (at ({xy[t, i, 0]:.1f}, {xy[t, i, 1]:.1f}) m)"
        if z is not None and self.terrain is None and z.min() < 0.0:
            return f"a rover fell through the ground (height {z.min():.2f} m)"
        if z is not None and self.terrain is not None:
            depth = self.terrain.height_at(xy) - z  # [T, N] how far each body frame is under the surface
            if depth.max() > 0.0:
                t, i = np.unravel_index(int(depth.argmax()), depth.shape)
                return f"rover {i} fell through the terrain ({depth[t, i]:.2f} m under its surface)"
        return ""

    def _health(self, warned: np.ndarray) -> tuple[bool, str]:
        d = self.data
        new = np.flatnonzero(warned)
        if new.size:
            names = [mujoco.mjtWarning(int(w)).name for w in new]
            return True, f"MuJoCo warnings {names}"
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            return True, "non-finite state"
        speed = self.index.rovers.planar_speed(d)
        if speed.max(initial=0.0) > self.cfg.runaway_speed:
            return True, f"runaway rover at {speed.max():.1f} m/s"
        upright = d.xmat[self.index.rovers.bodies, 8]  # z of each body's up axis
        if upright.min(initial=1.0) < 0.5:
            return True, "a rover tipped over (more than 60 degrees)"
        return False, ""
