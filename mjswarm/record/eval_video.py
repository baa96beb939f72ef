"""Record evaluation episodes of a policy to an H.264 video (and optionally an MCAP log).

Used by ``mjswarm-render`` and by training (``record_eval_video`` every K iterations). Importing
this module creates no GL context and imports no renderer: that happens inside the call.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.features import as_seen_by
from mjswarm.policies import bind_env
from mjswarm.record.episode import EpisodeRecord, run_episode
from mjswarm.record.video import check_writable


def episode_env_config(cfg: Any, backend: str | None = None) -> EnvConfig:
    """A one-environment copy of ``cfg`` (a Config or an EnvConfig) without the critic's grid, its state on the
    host (episodes are recorded from host arrays; a device-resident state steps as the host state does)."""
    env = cfg.env if hasattr(cfg, "env") else cfg
    changes: dict[str, Any] = {"num_envs": 1, "occupancy_grid": False, "occupancy": "raster", "device": "host"}
    if backend is not None:
        changes["backend"] = backend
    return dataclasses.replace(env, **changes)


def record_episodes(policy, cfg: Any, episodes: int = 1, seed: int = 0, backend: str | None = None,
                    max_steps: int | None = None, deterministic: bool = True) -> list[EpisodeRecord]:
    """Run ``episodes`` episodes of ``policy`` (seeds ``seed``, ``seed + 1``, ...) and record them."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    env = make_env(as_seen_by(policy, episode_env_config(cfg, backend)), autoreset=False)
    bind_env(policy, env)
    try:
        return [run_episode(env, lambda obs: policy.act(obs, deterministic=deterministic), seed + k, max_steps)
                for k in range(episodes)]
    finally:
        env.close()


def render_video(records: list[EpisodeRecord], path: str | Path, size: int = 480, camera: str = "top",
                 trail: int = 20, beams_of: int | None = 0, fps: float = 10.0,
                 env_cfg: EnvConfig | None = None) -> Path:
    """Render ``records`` one after another into the mp4 at ``path`` (atomically), each in the backend's
    MuJoCo scene of its layout (settings: ``env_cfg`` with the records' params; default: defaults)."""
    from mjswarm.gl import select_gl_backend

    select_gl_backend()
    from mjswarm.record.render import EpisodeRenderer
    from mjswarm.record.video import VideoWriter

    if size % 2:
        raise ValueError(f"--size must be even for H.264 (yuv420p), got {size}")
    if beams_of is not None and not 0 <= beams_of < records[0].num_agents:
        raise ValueError(f"beams_of must lie in [0, {records[0].num_agents - 1}], got {beams_of}")
    with EpisodeRenderer(size, camera, trail, beams_of, env_cfg) as renderer, VideoWriter(path, fps) as video:
        for record in records:
            for frame in renderer.frames(record):
                video.write(frame)
    return Path(path)


def record_eval_video(policy, cfg: Any, path: str | Path, seed: int = 0, episodes: int = 1, size: int = 480,
                      camera: str = "top", backend: str | None = None, mcap: str | Path | None = None,
                      trail: int = 20, beams_of: int | None = 0, fps: float = 10.0,
                      max_steps: int | None = None) -> list[EpisodeRecord]:
    """Run ``episodes`` deterministic episodes of ``policy`` in ``cfg``'s environment and write ``path``.

    ``policy`` is anything with ``act(obs, deterministic) -> [E, N, 2]``; ``cfg`` a Config or EnvConfig.
    Returns the recorded episodes. The video appears only when complete (temporary name + rename).
    """
    from mjswarm.gl import select_gl_backend

    select_gl_backend()  # before the mujoco backend (if any) imports mujoco
    check_writable(path)
    if mcap is not None:
        check_writable(mcap)
    records = record_episodes(policy, cfg, episodes, seed, backend, max_steps)
    render_video(records, path, size, camera, trail, beams_of, fps, episode_env_config(cfg, backend))
    if mcap is not None:
        from mjswarm.record.mcap_log import write_episodes_mcap

        write_episodes_mcap(records, mcap)
    return records
