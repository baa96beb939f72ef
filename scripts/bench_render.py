"""Benchmark recording: render fps at 480 and 720 px (top camera, overlays on) and what video costs training.

    .venv/bin/python scripts/bench_render.py [--steps 40] [--train-samples 2100]

Prints JSON. Rendering: one recorded 7-rover episode of the default map (140 targets, 15 rocks),
replayed in the MuJoCo scene with trails, one rover's beams and the banner. ``render_fps`` counts
frames only; ``render_cpu_ms_per_frame`` is this process's CPU time (all llvmpipe threads), which
depends less on other load than wall time; ``video_fps`` includes H.264 encoding;
``one_training_video`` is what a video every K iterations costs (a 100-step episode at 480 px).
Training: the same short IPPO run in fresh processes, once plain and once after importing the
recording module (what a train loop with its video hook switched off does); each reports whether
mujoco, OpenGL or the renderer got loaded.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mjswarm.gl import select_gl_backend  # noqa: E402

select_gl_backend(strict=False)  # before mujoco is first imported

ROOT = Path(__file__).resolve().parents[1]

TRAIN = """
import sys, time
t0 = time.perf_counter()
{extra}
from mjswarm.config import load_config
from mjswarm.learn.trainer import train
cfg = load_config(None, ["algo.name=ippo", "env.occupancy_grid=false", "env.num_envs=3",
                         "algo.batch_size=700", "train.total_samples={samples}", "train.tensorboard=false",
                         "train.progress=false", "train.checkpoint_every=1000"])
train(cfg, sys.argv[1])
loaded = sorted(m for m in sys.modules if m == "mujoco" or m.startswith(("OpenGL", "mjswarm.record.render",
                "mjswarm.gl", "mjswarm.envs.mujoco.replay")))
print(time.perf_counter() - t0, time.process_time(), loaded)
"""


def bench_render(steps: int, size: int) -> dict:
    from mjswarm.config import load_config
    from mjswarm.policies import RandomPolicy
    from mjswarm.record.eval_video import record_episodes
    from mjswarm.record.render import EpisodeRenderer
    from mjswarm.record.video import VideoWriter, probe_video

    cfg = load_config(None, [f"env.max_steps={steps}"])
    record = record_episodes(RandomPolicy(cfg.env.max_action, 0), cfg, 1, seed=0)[0]
    frames = record.steps + 1
    with EpisodeRenderer(size, "top", trail=20, beams_of=0) as renderer:
        renderer.frame(record, 0)  # scene compile and GL context are a one-off cost
        t0, c0 = time.perf_counter(), time.process_time()
        for t in range(frames):
            renderer.frame(record, t)
        render_s, render_cpu = time.perf_counter() - t0, time.process_time() - c0
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "bench.mp4"
            t0 = time.perf_counter()
            with VideoWriter(out, fps=10) as video:
                for frame in renderer.frames(record):
                    video.write(frame)
            video_s = time.perf_counter() - t0
            info = probe_video(out)
            size_kib = out.stat().st_size / 1024
    return {"size": size, "frames": frames, "render_fps": round(frames / render_s, 1),
            "render_cpu_ms_per_frame": round(1000 * render_cpu / frames, 1),
            "video_fps": round(frames / video_s, 1), "codec": info.codec, "pix_fmt": info.pix_fmt,
            "decoded_frames": info.frames, "mp4_kib": round(size_kib, 1)}


def bench_eval_video(steps: int) -> dict:
    """What one training video costs: a full default episode recorded and rendered at 480 px."""
    from mjswarm.config import load_config
    from mjswarm.policies import RandomPolicy
    from mjswarm.record.eval_video import record_eval_video

    cfg = load_config(None, [f"env.max_steps={steps}"])
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        records = record_eval_video(RandomPolicy(cfg.env.max_action, 0), cfg, Path(tmp) / "v.mp4", size=480)
        wall = time.perf_counter() - t0
    return {"steps": records[0].steps, "size": 480, "seconds": round(wall, 2)}


def bench_train(samples: int, extra: str) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", TRAIN.format(extra=extra, samples=samples), str(Path(tmp) / "r")],
                              capture_output=True, text=True, cwd=ROOT)
        wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    inner, cpu, loaded = proc.stdout.strip().split(" ", 2)
    return {"process_s": round(wall, 2), "train_s": round(float(inner), 2), "cpu_s": round(float(cpu), 2),
            "gl_or_renderer_loaded": eval(loaded)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--train-samples", type=int, default=2100)
    args = p.parse_args()
    out = {
        "machine": {"cpus": os.cpu_count(), "load_avg_1m": round(os.getloadavg()[0], 2),
                    "MUJOCO_GL": os.environ.get("MUJOCO_GL", "default")},
        "render": [bench_render(args.steps, s) for s in (480, 720)],
        "one_training_video": bench_eval_video(100),
        "train_video_off": bench_train(args.train_samples, ""),
        "train_video_off_import_only": bench_train(args.train_samples, "import mjswarm.record.eval_video"),
    }
    out["machine"]["load_avg_1m_after"] = round(os.getloadavg()[0], 2)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
