"""Show any rover state (e.g. a kinematic episode) inside the MuJoCo scene of its layout.

The one replay path of mjswarm: videos (``mjswarm.record.render``) and inspection both render
here. Build the scene of a layout with ``build_scene``, pose the rovers, hide collected markers
and render RGB frames from the scene's cameras ("top", "overview", "rover{i}/chase"), a tracking
or an orbiting free camera, through ``mujoco.Renderer`` (EGL off-screen). No physics runs here.

    replay = SceneReplay(layout, env_cfg)
    replay.set_state(positions[N, 2], targets_alive[T])
    frame = replay.render("top", 480, 480)   # uint8 [H, W, 3]
    frame = replay.render(replay.orbit(azimuth=30.0), 480, 640)

Rendering is tuned for speed on software GL (llvmpipe) in ways that only change pixels of this
replay's own model: coarse cylinder tessellation, no shadows, reflections or skybox.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco.scene import Scene, build_scene
from mjswarm.layout import Layout
from mjswarm.sensing.scene_index import HIDDEN, TARGET

VIDEO_SLICES = 16
"""Cylinder segments in replay frames (MuJoCo's default 28; markers cost llvmpipe per triangle)."""
VIDEO_STACKS = 2
"""Cylinder side stacks in replay frames (default 16; MuJoCo draws no cylinder with 1)."""

RendererFactory = Callable[[mujoco.MjModel, int, int], mujoco.Renderer]
Decorate = Callable[[mujoco.MjvScene], None]


def _default_renderer(model: mujoco.MjModel, height: int, width: int) -> mujoco.Renderer:
    return mujoco.Renderer(model, height=height, width=width)


class SceneReplay:
    """A scene whose rover poses and marker visibility are set from outside."""

    def __init__(self, layout: Layout, cfg: EnvConfig, scene: Scene | None = None,
                 renderer_factory: RendererFactory | None = None) -> None:
        self.scene = scene if scene is not None else build_scene(layout, cfg)
        self.model = self.scene.model
        quality = self.model.vis.quality
        quality.offsamples = 4  # smooth edges for videos (segmentation renders use 0)
        # Read when a render context is created: only this replay's model (and its renderers) change.
        quality.numslices, quality.numstacks = VIDEO_SLICES, VIDEO_STACKS
        self.data = mujoco.MjData(self.model)
        self.index = self.scene.index
        self.map_size = layout.map_size
        self._factory = renderer_factory or _default_renderer
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._previous: np.ndarray | None = None
        self.target_rgba = self.index.target_rgba.copy()
        """Colour of shown markers (callers may restyle them)."""
        self.scene_option = mujoco.MjvOption()
        """What frames show: every geom group (Renderer's default hides groups 3-5, markers included)."""
        self.scene_option.geomgroup[:] = 1
        self.set_state(layout.agents, np.ones(len(layout.targets), dtype=bool))

    def set_state(self, positions: np.ndarray, targets_alive: np.ndarray, yaw: np.ndarray | None = None) -> None:
        """Rovers at ``positions`` [N, 2] (heading ``yaw`` [N], default: direction of travel since the
        last call), markers shown where ``targets_alive`` [T] holds."""
        positions = np.asarray(positions, dtype=np.float64)
        if yaw is None:
            if self._previous is None:
                yaw = np.zeros(len(positions))
            else:
                step = positions - self._previous
                yaw = np.arctan2(step[:, 1], step[:, 0])
                still = np.hypot(step[:, 0], step[:, 1]) < 1e-6
                yaw[still] = self.index.rovers.headings(self.data)[still]
        self._previous = positions.copy()
        alive = np.asarray(targets_alive, dtype=bool)
        geoms = self.index.targets
        self.model.geom_group[geoms] = np.where(alive, TARGET, HIDDEN)
        self.model.geom_rgba[geoms] = self.target_rgba
        self.model.geom_rgba[geoms[~alive], 3] = 0.0  # alpha 0: not drawn
        self.index.rovers.place(self.data, positions, np.asarray(yaw, dtype=np.float64))
        mujoco.mj_forward(self.model, self.data)

    def orbit(self, azimuth: float, elevation: float = -45.0, distance: float | None = None) -> mujoco.MjvCamera:
        """A free camera circling the map centre (degrees)."""
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        w, h = self.map_size
        cam.lookat[:] = (w / 2, h / 2, 0.0)
        cam.distance = distance if distance is not None else 1.2 * max(w, h)
        cam.azimuth, cam.elevation = azimuth, elevation
        return cam

    def track(self, rover: int, distance: float = 30.0, elevation: float = -55.0,
              azimuth: float = 90.0) -> mujoco.MjvCamera:
        """A camera following rover ``rover`` (degrees)."""
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = int(self.index.rovers.bodies[rover])
        cam.distance, cam.elevation, cam.azimuth = distance, elevation, azimuth
        return cam

    def renderer(self, height: int, width: int) -> mujoco.Renderer:
        """The (cached) renderer of frames ``height`` x ``width``."""
        key = (height, width)
        renderer = self._renderers.get(key)
        if renderer is None:
            self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width)
            self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
            renderer = self._renderers[key] = self._factory(self.model, height, width)
        return renderer

    def render(self, camera: str | int | mujoco.MjvCamera = "top", height: int = 480, width: int = 480,
               decorate: Decorate | None = None) -> np.ndarray:
        """uint8 [height, width, 3] RGB frame of the current state; ``decorate`` may append geoms
        (trails, beams) to the ``MjvScene`` before it is drawn."""
        renderer = self.renderer(height, width)
        renderer.update_scene(self.data, camera=camera, scene_option=self.scene_option)
        flags = renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # shadows cost ~4x on llvmpipe
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        if decorate is not None:
            decorate(renderer.scene)
        return renderer.render().copy()

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
