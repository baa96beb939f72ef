"""The built wheel works outside any checkout: packaged presets and rover assets, MuJoCo training, rendering."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from helpers import TINY_RUN

ROOT = Path(__file__).resolve().parents[1]


def run(cmd: list, cwd: Path, env: dict, timeout: int = 300) -> subprocess.CompletedProcess:
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, f"{cmd}\n{p.stdout}\n{p.stderr}"
    return p


@pytest.mark.slow
def test_wheel_installs_and_trains_and_renders_from_outside_the_checkout(tmp_path):
    dist = tmp_path / "dist"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", dist, ROOT],
        tmp_path, env)
    (wheel,) = dist.glob("mjswarm-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"mjswarm/configs/quick.yaml", "mjswarm/configs/mujoco/slide.yaml",
            "mjswarm/assets/rovers/slide.xml", "mjswarm/assets/rovers/diffdrive.xml"} <= names
    # A bare venv that sees the pinned dependencies of this interpreter (not its editable mjswarm, whose
    # finder is set up by a .pth file that a plain path entry does not run), plus the wheel itself.
    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", venv], tmp_path, env)
    python = venv / "bin" / "python"
    site = Path(run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], tmp_path, env)
                .stdout.strip())
    (site / "pinned_deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    run([sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-deps", wheel], tmp_path, env)
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = run([python, "-c", "import mjswarm.resources as r; print(r.data_path('configs'))"], work, env).stdout
    assert str(ROOT) not in where and str(venv) in where
    bin_ = venv / "bin"
    tiny = [*TINY_RUN, "train.total_samples=120", "train.progress=false", "train.tensorboard=false",
            "train.final_eval_episodes=0", "env.mujoco.workers=1"]
    run([bin_ / "mjswarm-train", "--config", "mujoco/slide", "--out", "run", "--set", *tiny], work, env)
    assert (work / "run" / "policy.pt").is_file()
    run([bin_ / "mjswarm-render", "run", "--out", "episode.mp4", "--steps", "3", "--size", "96"], work, env)
    assert (work / "episode.mp4").stat().st_size > 0
    run([bin_ / "mjswarm-eval", "planner", "--config", "configs/quick.yaml", "--episodes", "1", "--steps", "5"],
        work, env)
    # named tasks ship with the package: list them, train on a MuJoCo one (its own 7-rover world, one iteration)
    listed = run([bin_ / "mjswarm-tasks", "--json"], work, env).stdout
    assert "thesis_rich_mujoco_slide" in {t["name"] for t in json.loads(listed)}
    one_iteration = ["env.num_envs=1", "algo.batch_size=700", "train.total_samples=700", "train.progress=false",
                     "train.tensorboard=false", "train.final_eval_episodes=0", "env.mujoco.workers=1",
                     "train.device=cpu"]
    run([bin_ / "mjswarm-train", "--task", "thesis_rich_mujoco_slide", "--out", "task_run", "--set", *one_iteration],
        work, env)
    assert (work / "task_run" / "policy.pt").is_file()
