"""Evaluation videos during training, switched by ``train.video_every`` (0 = never).

The train loop calls :func:`prepare_training_video` once before it builds its environment and
:func:`maybe_record_training_video` after every iteration. With video off both return at once:
nothing here imports mujoco, OpenGL or the renderer, and no GL context is created.
``train.video_every`` switches the videos; each shows VIDEO_EPISODES episode(s) at VIDEO_SIZE pixels
from the VIDEO_CAMERA camera (fixed: the strict config loader has no fields for them).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

VIDEO_EPISODES = 1
VIDEO_SIZE = 480
VIDEO_CAMERA = "top"

VIDEO_SEED_OFFSET = 20_000
"""Videos use seed train.seed + this, so every iteration's video shows the same episode."""


def video_every(cfg: Any) -> int:
    return int(cfg.train.video_every)


def prepare_training_video(cfg: Any) -> None:
    """With video on: pick the GL backend before mujoco is imported and fail now, not hours in, if it is unusable."""
    if video_every(cfg) <= 0:
        return
    from mjswarm.gl import create_renderer, select_gl_backend

    select_gl_backend()
    import mujoco

    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
    create_renderer(model, 16, 16).close()


def maybe_record_training_video(cfg: Any, run_dir: str | Path, iteration: int,
                                make_policy: Callable[[], Any]) -> Path | None:
    """Write RUN/videos/iter_<iteration>.mp4 when ``iteration`` is a multiple of ``train.video_every``.

    ``make_policy`` builds the deterministic policy only when a video is due. A failure is reported
    on stderr and training goes on (the video file is never left half-written).
    """
    every = video_every(cfg)
    if every <= 0 or iteration % every != 0:
        return None
    from mjswarm.record.eval_video import record_eval_video

    path = Path(run_dir) / "videos" / f"iter_{iteration:06d}.mp4"
    try:
        record_eval_video(make_policy(), cfg, path, seed=cfg.train.seed + VIDEO_SEED_OFFSET,
                          episodes=VIDEO_EPISODES, size=VIDEO_SIZE, camera=VIDEO_CAMERA)
    except (RuntimeError, OSError, ValueError) as exc:
        print(f"warning: iteration {iteration}: no video: {exc}", file=sys.stderr)
        return None
    return path
