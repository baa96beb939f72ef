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
    policy = Policy(Actor(cfg.env.policy_dim, cfg.algo), cfg)
    out = tmp_path / "videos" / "iter_000010.mp4"
    records = record_eval_video(policy, cfg, out, seed=5, episodes=1, size=64, mcap=tmp_path / "iter.mcap")
    assert len(records) == 1 and records[0].seed == 5
    info = probe_video(out)
    assert (info.codec, info.frames, info.width) == ("h264", records[0].steps + 1, 64)
    assert (tmp_path / "iter.mcap").stat().st_size > 0


def test_training_hook_records_every_k(tmp_path, monkeypatch):
    from mjswarm.policies import ZeroPolicy
    from mjswarm.record import training_video
    from mjswarm.record.training_video import maybe_record_training_video, prepare_training_video

    cfg = load_config(None, ["env.num_agents=2", "env.max_steps=3", "env.layout.num_targets=20"])
    cfg.train.video_every = 2
    monkeypatch.setattr(training_video, "VIDEO_SIZE", 64)  # small frames: a fast test
    prepare_training_video(cfg)
    built = []

    def make_policy():
        built.append(1)
        return ZeroPolicy()

    assert maybe_record_training_video(cfg, tmp_path, 1, make_policy) is None and not built
    path = maybe_record_training_video(cfg, tmp_path, 2, make_policy)
    assert path == tmp_path / "videos" / "iter_000002.mp4" and built == [1]
    assert probe_video(path).frames == 4
    cfg.train.video_every = 0
    assert maybe_record_training_video(cfg, tmp_path, 4, make_policy) is None


def test_no_renderer_without_video():
    """Importing the training loop and the video hooks, and calling them with video off, loads no GL."""
    code = (
        "import sys, mjswarm.record.eval_video, mjswarm.learn.trainer, mjswarm.cli.train\n"
        "from mjswarm.config import load_config\n"
        "from mjswarm.record.training_video import maybe_record_training_video, prepare_training_video\n"
        "cfg = load_config(None, [])\n"
        "prepare_training_video(cfg)\n"
        "assert maybe_record_training_video(cfg, '.', 10, lambda: None) is None\n"
        "bad = [m for m in sys.modules if m == 'mujoco' or m.startswith(('OpenGL', 'mjswarm.record.render',"
        " 'mjswarm.gl', 'mjswarm.envs.mujoco.replay'))]\n"
        "print(bad)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_train_writes_videos_every_k(tmp_path, monkeypatch):
    from mjswarm.learn.trainer import train
    from mjswarm.record import training_video

    cfg = load_config(None, ["env.num_agents=2", "env.max_steps=5", "env.num_envs=2", "algo.name=ippo",
                             "env.occupancy_grid=false", "algo.batch_size=20", "train.total_samples=60",
                             "train.tensorboard=false", "train.progress=false", "train.video_every=2",
                             "env.layout.num_targets=20"])
    monkeypatch.setattr(training_video, "VIDEO_SIZE", 64)
    train(cfg, tmp_path / "run")
    videos = sorted(p.name for p in (tmp_path / "run" / "videos").iterdir())
    assert videos == ["iter_000002.mp4"]  # 3 iterations of 20 samples, a video every 2
    assert probe_video(tmp_path / "run" / "videos" / videos[0]).frames == 6
