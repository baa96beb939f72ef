"""Render recorded episodes to RGB frames through MuJoCo's off-screen renderer.

Import this module only after :func:`mjswarm.record.gl.select_gl_backend` (it imports mujoco).
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from typing import Literal

import mujoco
import numpy as np

from mjswarm.layout import Layout
from mjswarm.record.episode import EpisodeRecord
from mjswarm.record.gl import create_renderer
from mjswarm.record.overlay import add_beams, add_trails, draw_banner
from mjswarm.record.scene import TARGETS, ReplayScene, rover_colours

Camera = Literal["top", "follow", "orbit"]
CAMERAS = ("top", "follow", "orbit")


def _layout_key(layout: Layout) -> str:
    h = hashlib.sha1()
    for a in (np.asarray(layout.map_size), layout.agents, layout.targets, layout.obstacles):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


class EpisodeRenderer:
    """Frames of episodes: the replay scene plus trails, one rover's beams and a step / targets banner."""

    def __init__(self, size: int = 480, camera: Camera = "top", trail: int = 20, beams_of: int | None = 0) -> None:
        if camera not in CAMERAS:
            raise ValueError(f"camera must be one of {list(CAMERAS)}, got {camera!r}")
        if not 16 <= size <= 2160:
            raise ValueError(f"size must lie in [16, 2160] pixels, got {size}")
        self.size = size
        self.camera = camera
        self.trail = trail
        self.beams_of = beams_of
        self._key: str | None = None
        self._scene: ReplayScene | None = None
        self._renderer = None
        self._headings: tuple[EpisodeRecord, np.ndarray] | None = None
        self.option = mujoco.MjvOption()
        self.option.geomgroup[:] = 0
        self.option.geomgroup[:TARGETS + 1] = 1  # the renderer shows groups 0-2 only by default

    def _prepare(self, record: EpisodeRecord) -> ReplayScene:
        key = _layout_key(record.layout)
        if key != self._key:  # rich layouts change every episode: new model, new GL context
            self.close()
            self._scene = ReplayScene(record.layout, record.params, max_size=max(self.size, 64))
            self._renderer = create_renderer(self._scene.model, self.size, self.size)
            self._key = key
        return self._scene

    def _camera(self, scene: ReplayScene, t: int, steps: int) -> int | mujoco.MjvCamera:
        if self.camera == "top":
            return scene.model.camera("top").id
        cam = mujoco.MjvCamera()
        if self.camera == "follow":
            rover = self.beams_of if self.beams_of is not None else 0
            cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            cam.trackbodyid = int(scene.rover_bodies[rover])
            cam.distance, cam.elevation, cam.azimuth = 30.0, -55.0, 90.0
        else:
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:] = scene.centre
            cam.distance = 0.85 * scene.extent
            cam.elevation = -45.0
            cam.azimuth = 90.0 + 360.0 * t / max(steps, 1)
        return cam

    def frame(self, record: EpisodeRecord, t: int) -> np.ndarray:
        """The RGB frame [size, size, 3] uint8 of state ``t`` of ``record``."""
        scene = self._prepare(record)
        if self._headings is None or self._headings[0] is not record:
            self._headings = (record, record.headings())
        scene.set_state(record.positions[t], record.alive[t], self._headings[1][t])
        r = self._renderer
        r.update_scene(scene.data, camera=self._camera(scene, t, record.steps), scene_option=self.option)
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0  # shadows cost ~4x on llvmpipe
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        scale = self.size / 480
        add_trails(r.scene, record.positions[: t + 1], rover_colours(record.num_agents), self.trail, scale=scale)
        if self.beams_of is not None:
            z = float(record.params.get("beam_height", 0.4))
            add_beams(r.scene, record.positions[t, self.beams_of], record.scan(t, self.beams_of),
                      float(record.params["lidar_range"]), z, scale=scale)
        img = r.render().copy()
        lines = [f"step {t}/{record.steps}", f"targets {record.found_by(t)}/{record.total_targets}"]
        return draw_banner(img, lines)

    def frames(self, record: EpisodeRecord) -> Iterator[np.ndarray]:
        """Every state of ``record`` (reset and each step) as one frame."""
        for t in range(record.steps + 1):
            yield self.frame(record, t)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
        self._renderer = None
        self._scene = None
        self._key = None

    def __enter__(self) -> EpisodeRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
