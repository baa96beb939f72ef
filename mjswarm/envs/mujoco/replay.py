"""Show any rover state (e.g. a kinematic episode) inside the MuJoCo scene of its layout.

For recordings: build the scene of a layout, pose the rovers, hide collected markers and render
RGB frames from the scene's cameras ("top", "overview", "rover{i}/chase") or an orbiting free
camera, through ``mujoco.Renderer`` (EGL off-screen). No physics runs here.

    replay = SceneReplay(layout, env_cfg)
    replay.set_state(positions[N, 2], targets_alive[T])
    frame = replay.render("top", 480, 480)   # uint8 [H, W, 3]
    frame = replay.render(replay.orbit(azimuth=30.0), 480, 640)
"""

from __future__ import annotations

import mujoco
import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco.scene import HIDDEN, TARGET, Scene, build_scene
from mjswarm.layout import Layout


class SceneReplay:
    """A scene whose rover poses and marker visibility are set from outside."""

    def __init__(self, layout: Layout, cfg: EnvConfig, scene: Scene | None = None) -> None:
        self.scene = scene if scene is not None else build_scene(layout, cfg)
        self.model = self.scene.model
        self.model.vis.quality.offsamples = 4  # smooth edges for videos (segmentation renders use 0)
        self.data = mujoco.MjData(self.model)
        self.index = self.scene.index
        self.map_size = layout.map_size
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._previous: np.ndarray | None = None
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
        self.model.geom_rgba[geoms] = self.index.target_rgba
        self.model.geom_rgba[geoms[~alive], 3] = 0.0
        self.index.rovers.place(self.data, positions, yaw)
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

    def render(self, camera: str | int | mujoco.MjvCamera = "top", height: int = 480, width: int = 480) -> np.ndarray:
        """uint8 [height, width, 3] RGB frame of the current state (sizes up to 1280 x 1280)."""
        key = (height, width)
        renderer = self._renderers.get(key)
        if renderer is None:
            self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, width)
            self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, height)
            renderer = self._renderers[key] = mujoco.Renderer(self.model, height, width)
        renderer.update_scene(self.data, camera=camera, scene_option=self.scene_option)
        return renderer.render().copy()

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
