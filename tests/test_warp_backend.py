"""The MuJoCo Warp backend (CPU Warp device) against the mujoco backend on the same layouts and actions."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco_warp")

from mjswarm.config import load_config  # noqa: E402
from mjswarm.envs import make_env  # noqa: E402

SETS = ["env.num_envs=4", "env.occupancy_grid=false", "algo.name=ippo", "env.occupancy=raster"]


@pytest.mark.slow
def test_warp_reproduces_the_mujoco_backend() -> None:
    mujoco_env = make_env(load_config("configs/mujoco/slide.yaml", SETS).env)
    warp_env = make_env(load_config("configs/mujoco/slide.yaml", [*SETS, "env.backend=warp"]).env)
    om, ow = mujoco_env.reset(3), warp_env.reset(3)
    np.testing.assert_array_equal(mujoco_env.positions, warp_env.positions)
    np.testing.assert_allclose(om.lidar, ow.lidar, atol=0.01)
    rng = np.random.default_rng(0)
    for _ in range(3):
        actions = rng.uniform(-1, 1, (4, 7, 2))
        rm, rw = mujoco_env.step(actions), warp_env.step(actions)
        np.testing.assert_allclose(warp_env.positions, mujoco_env.positions, atol=0.05)
        np.testing.assert_allclose(rw.obs.lidar, rm.obs.lidar, atol=0.01)
        np.testing.assert_array_equal(rw.info["found"], rm.info["found"])
        np.testing.assert_array_equal(warp_env.targets_alive, mujoco_env.targets_alive)


@pytest.mark.slow
def test_the_gpu_check_benchmark_runs_on_the_cpu(tmp_path: Path) -> None:
    out = tmp_path / "warp.json"
    root = Path(__file__).resolve().parents[1]
    subprocess.run([sys.executable, "scripts/bench_warp.py", "--sizes", "2", "--steps", "1", "--learner-samples", "0",
                    "--out", str(out)], cwd=root, check=True, timeout=600)
    data = json.loads(out.read_text())
    assert data["device"].startswith("cpu") and data["peak_gpu_memory_mib"] is None
    assert [r["num_envs"] for r in data["rows"]] == [2] and data["rows"][0]["guidance_steps_per_s"] > 0
