"""Videos during training: record_eval_video works with a learner policy and costs nothing when unused."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from mjswarm.config import load_config
from mjswarm.record.eval_video import record_eval_video
from mjswarm.record.video import probe_video

ROOT = Path(__file__).resolve().parents[1]


def test_record_eval_video_with_learner_policy(tmp_path):
    from mjswarm.learn.networks import Actor
    from mjswarm.learn.policy import Policy

    cfg = load_config(None, ["env.num_agents=2", "env.max_steps=4", "env.layout.num_targets=20"])
    policy = Policy(Actor(cfg.env.obs_dim, cfg.algo), cfg)
    out = tmp_path / "videos" / "iter_000010.mp4"
    records = record_eval_video(policy, cfg, out, seed=5, episodes=1, size=64, mcap=tmp_path / "iter.mcap")
    assert len(records) == 1 and records[0].seed == 5
    info = probe_video(out)
    assert (info.codec, info.frames, info.width) == ("h264", records[0].steps + 1, 64)
    assert (tmp_path / "iter.mcap").stat().st_size > 0


def test_no_renderer_without_video():
    """Importing the training loop and this module creates no GL context and imports no renderer."""
    code = (
        "import sys, mjswarm.record.eval_video, mjswarm.learn.trainer, mjswarm.cli.train\n"
        "bad = [m for m in sys.modules if m == 'mujoco' or m.startswith(('OpenGL', 'mjswarm.record.render',"
        " 'mjswarm.record.gl', 'mjswarm.record.scene'))]\n"
        "print(bad)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
