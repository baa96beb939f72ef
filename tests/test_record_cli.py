"""mjswarm-render end to end: decoded mp4 and MCAP, checkpoints, and clear errors that leave no file."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from mjswarm.cli.render import _load, build_parser, first_seed, main
from mjswarm.record.mcap_log import read_mcap_messages
from mjswarm.record.video import probe_video

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["--set", "env.num_agents=3", "--set", "env.max_steps=5", "--set", "env.layout.num_targets=30",
         "--set", "env.layout.num_obstacles=4"]


def test_random_policy_video_and_mcap(tmp_path, capsys):
    out, log = tmp_path / "v" / "random.mp4", tmp_path / "random.mcap"
    rc = main(["--policy", "random", *SMALL, "--out", str(out), "--size", "96", "--episodes", "2",
               "--mcap", str(log), "--camera", "top", "--strip", str(tmp_path / "strip.png")])
    assert rc == 0, capsys.readouterr().err
    info = probe_video(out)
    assert (info.codec, info.width, info.height, info.frames) == ("h264", 96, 96, 2 * 6)
    topics = {topic for topic, *_ in read_mcap_messages(log)}
    assert {"/scene/static", "/rover2/lidar", "/metrics"} <= topics
    assert (tmp_path / "strip.png").stat().st_size > 1000
    out = capsys.readouterr().out
    assert "2 episode(s), 12 frames" in out and out.count("/30 targets explored") == 2  # the scenario's headline
    assert main(["--policy", "zero", *SMALL, "--set", "env.scenario=coverage", "--out", str(tmp_path / "c.mp4"),
                 "--size", "64"]) == 0
    assert "% of the free area covered" in capsys.readouterr().out


def test_a_checkpoint_plays_a_tasks_environment_from_its_evaluation_seed(tmp_path, capsys):
    """--task: a committed kinematic policy rendered on the terrain task's MuJoCo world, from the task's
    evaluation seed; --config beside --task and an unknown task are refused before anything is written."""
    from mjswarm.tasks import get_task

    policy = str(ROOT / "results/baselines/policies/thesis_rich_mappo_s0.pt")
    args = build_parser().parse_args([policy, "--task", "thesis_rich_mujoco_terrain", "--out", "x.mp4"])
    _, env = _load(args, 0)
    assert (env.backend, env.mujoco.world, env.mujoco.rover) == ("mujoco", "terrain", "diffdrive")
    assert first_seed(args) == get_task("thesis_rich_mujoco_terrain").protocol.seed
    assert first_seed(build_parser().parse_args([policy, "--out", "x.mp4"])) == 0
    out = tmp_path / "terrain.mp4"
    assert main([policy, "--task", "thesis_rich_mujoco_terrain", "--steps", "1", "--size", "64", "--out", str(out)]) \
        == 0
    printed = capsys.readouterr().out
    assert probe_video(out).frames == 2 and "1 episode(s), 2 frames" in printed and "targets by step 1" in printed
    for bad, expect in [(["--policy", "zero", "--task", "thesis_rich", "--config", "quick"], "drop --config"),
                        (["--policy", "zero", "--task", "thesis_rch"], "thesis_rich")]:
        assert main([*bad, "--out", str(tmp_path / "bad.mp4")]) == 2
        assert expect in capsys.readouterr().err
    assert not (tmp_path / "bad.mp4").exists()


def _run(*args: str, **env: str) -> subprocess.CompletedProcess:
    full = {**os.environ, **env}
    return subprocess.run([sys.executable, "-m", "mjswarm.cli.render", *args], capture_output=True, text=True,
                          cwd=ROOT, env=full, timeout=120)


def test_missing_checkpoint(tmp_path):
    out = tmp_path / "x.mp4"
    assert main([str(tmp_path / "nope"), "--out", str(out)]) == 2
    assert not out.exists()


def test_unwritable_path(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["--policy", "zero", *SMALL, "--out", str(blocker / "a.mp4")]) == 2
    assert "cannot create the folder" in capsys.readouterr().err


@pytest.mark.parametrize("gl, expect", [("bogus", "MUJOCO_GL=egl"), ("glfw", "needs a display")])
def test_unusable_gl_backend(tmp_path, gl, expect):
    out = tmp_path / "gl.mp4"
    proc = _run("--policy", "zero", *SMALL, "--out", str(out), "--size", "64", MUJOCO_GL=gl, DISPLAY="")
    assert proc.returncode == 2, proc.stderr
    assert expect in proc.stderr and "apt-get install" in proc.stderr
    assert list(tmp_path.iterdir()) == [], "no half-written video"


def test_osmesa_fallback(tmp_path):
    out = tmp_path / "osmesa.mp4"
    proc = _run("--policy", "zero", *SMALL, "--set", "env.max_steps=1", "--out", str(out), "--size", "64",
                MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa")
    if proc.returncode != 0 and "libosmesa6" in proc.stderr:
        pytest.skip("OSMesa is not installed here")
    assert proc.returncode == 0, proc.stderr
    assert probe_video(out).frames == 2


@pytest.mark.slow
def test_checkpoint_mujoco_backend_orbit(tmp_path):
    pytest.importorskip("mjswarm.envs.mujoco")
    run = _tiny_run(tmp_path)
    out = tmp_path / "ckpt.mp4"
    assert main([str(run), "--out", str(out), "--backend", "mujoco", "--camera", "orbit", "--size", "128"]) == 0
    assert probe_video(out).frames == 11


def _tiny_run(tmp_path: Path) -> Path:
    from mjswarm.config import load_config
    from mjswarm.learn.trainer import train

    cfg = load_config(None, ["env.num_agents=3", "env.max_steps=10", "env.num_envs=2", "algo.name=ippo",
                             "env.occupancy_grid=false", "algo.batch_size=60", "train.total_samples=60",
                             "train.tensorboard=false", "train.progress=false", "env.layout.num_targets=30"])
    run = tmp_path / "run"
    train(cfg, run)
    return run


def test_eval_mcap_from_checkpoint(tmp_path, capsys):
    from mjswarm.cli.eval import main as eval_main

    run = _tiny_run(tmp_path)
    log = tmp_path / "eval.mcap"
    assert eval_main([str(run), "--episodes", "2", "--steps", "4", "--mcap", str(log)]) == 0, capsys.readouterr().err
    topics = [topic for topic, *_ in read_mcap_messages(log)]
    assert topics.count("/episode") == 2 and topics.count("/rover0/lidar") == 2 * 5
    out = tmp_path / "ckpt.mp4"
    assert main([str(run / "checkpoints" / "final.pt"), "--out", str(out), "--size", "64", "--steps", "3"]) == 0
    assert probe_video(out).frames == 4


@pytest.mark.slow
def test_the_documentation_media_render_from_their_script(tmp_path):
    """scripts/render_media.sh renders the docs' two videos (a whole 100-step episode each) and their strips."""
    proc = subprocess.run(["bash", "scripts/render_media.sh"], cwd=ROOT, capture_output=True, text=True,
                          env={**os.environ, "MEDIA_OUT": str(tmp_path)}, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in ["thesis_rich_kinematic", "thesis_rich_mujoco_terrain"]:
        assert probe_video(tmp_path / f"{name}.mp4").frames == 101
        assert (tmp_path / f"{name}_strip.png").stat().st_size > 10_000
        assert (ROOT / "results" / "media" / f"{name}.mp4").is_file()  # what the docs show is committed
