"""Render recorded episodes to RGB frames inside the backend's MuJoCo scene of their layout.

Every episode, kinematic or mujoco, is replayed through ``mjswarm.envs.mujoco.replay.SceneReplay``
in the scene ``build_scene(record.layout, env_cfg)`` makes, so both backends look alike. Import
this module only after :func:`mjswarm.gl.select_gl_backend` (it imports mujoco).
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Iterator
from typing import Literal

import mujoco
import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco.replay import SceneReplay
from mjswarm.gl import create_renderer
from mjswarm.layout import Layout
from mjswarm.record.episode import EpisodeRecord
from mjswarm.record.overlay import add_beams, add_trails, draw_banner
from mjswarm.record.style import TARGET_RGBA, rover_colours

Camera = Literal["top", "follow", "orbit"]
CAMERAS = ("top", "follow", "orbit")


def replay_env_config(record: EpisodeRecord, cfg: EnvConfig | None = None) -> EnvConfig:
    """The env config of the scene ``record`` is replayed in: ``cfg`` (default: defaults) with the
    recorded sizes (``record.params``) and the layout's rover count."""
    env = dataclasses.replace(cfg) if cfg is not None else EnvConfig()
    p = record.params
    env.num_agents = record.num_agents
    for name in ("rover_radius", "target_radius", "collision_radius"):
        if name in p:
            setattr(env, name, float(p[name]))
    mj = dataclasses.replace(env.mujoco)
    for name in ("rock_height", "wall_thickness", "marker_height", "beam_height"):
        if name in p:
            setattr(mj, name, float(p[name]))
    if "rover" in p:
        mj.rover = p["rover"]
    env.mujoco = mj
    return env


def _scene_key(record: EpisodeRecord, cfg: EnvConfig) -> str:
    layout: Layout = record.layout
    h = hashlib.sha1()
    for a in (np.asarray(layout.map_size), layout.agents, layout.targets, layout.obstacles):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    h.update(repr(cfg).encode())
    return h.hexdigest()


class EpisodeRenderer:
    """Frames of episodes: the backend's scene plus trails, one rover's beams and a step / targets banner.

    ``env_cfg`` gives the scene's settings (rover model, physics sizes); by default they are rebuilt
    from each record's ``params`` on top of ``EnvConfig()`` defaults.
    """

    def __init__(self, size: int = 480, camera: Camera = "top", trail: int = 20, beams_of: int | None = 0,
                 env_cfg: EnvConfig | None = None) -> None:
        if camera not in CAMERAS:
            raise ValueError(f"camera must be one of {list(CAMERAS)}, got {camera!r}")
        if not 16 <= size <= 2160:
            raise ValueError(f"size must lie in [16, 2160] pixels, got {size}")
        self.size = size
        self.camera = camera
        self.trail = trail
        self.beams_of = beams_of
        self.env_cfg = env_cfg
        self._key: str | None = None
        self._replay: SceneReplay | None = None
        self._headings: tuple[EpisodeRecord, np.ndarray] | None = None

    def _prepare(self, record: EpisodeRecord) -> SceneReplay:
        cfg = replay_env_config(record, self.env_cfg)
        key = _scene_key(record, cfg)
        if key != self._key:  # rich layouts change every episode: new model, new GL context
            self.close()
            replay = SceneReplay(record.layout, cfg, renderer_factory=create_renderer)
            # Video palette (this model only): tab10 rover shells as in the figures and trails, opaque markers.
            replay.model.geom_rgba[replay.index.rovers.shells] = rover_colours(record.num_agents)
            replay.target_rgba[:] = TARGET_RGBA
            replay.renderer(self.size, self.size)  # the GL context now: errors surface before any frame
            self._replay, self._key = replay, key
        return self._replay

    @property
    def replay(self) -> SceneReplay | None:
        """The replay (scene, model, data) of the episode drawn last; None before the first frame."""
        return self._replay

    def _camera(self, replay: SceneReplay, t: int, steps: int) -> str | mujoco.MjvCamera:
        if self.camera == "top":
            return "top"
        if self.camera == "follow":
            return replay.track(self.beams_of if self.beams_of is not None else 0)
        w, h = replay.map_size
        return replay.orbit(azimuth=90.0 + 360.0 * t / max(steps, 1), elevation=-45.0,
                            distance=0.85 * float(np.hypot(w, h)))

    def frame(self, record: EpisodeRecord, t: int) -> np.ndarray:
        """The RGB frame [size, size, 3] uint8 of state ``t`` of ``record``."""
        replay = self._prepare(record)
        if self._headings is None or self._headings[0] is not record:
            self._headings = (record, record.headings())
        replay.set_state(record.positions[t], record.alive[t], self._headings[1][t])
        scale = self.size / 480

        def decorate(scene: mujoco.MjvScene) -> None:
            add_trails(scene, record.positions[: t + 1], rover_colours(record.num_agents), self.trail, scale=scale)
            if self.beams_of is not None:
                z = float(record.params.get("beam_height", 0.4))
                add_beams(scene, record.positions[t, self.beams_of], record.scan(t, self.beams_of),
                          float(record.params["lidar_range"]), z, scale=scale)

        img = replay.render(self._camera(replay, t, record.steps), self.size, self.size, decorate)
        lines = [f"step {t}/{record.steps}", f"targets {record.found_by(t)}/{record.total_targets}"]
        return draw_banner(img, lines)

    def frames(self, record: EpisodeRecord) -> Iterator[np.ndarray]:
        """Every state of ``record`` (reset and each step) as one frame."""
        for t in range(record.steps + 1):
            yield self.frame(record, t)

    def close(self) -> None:
        if self._replay is not None:
            self._replay.close()
        self._replay = None
        self._key = None

    def __enter__(self) -> EpisodeRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
