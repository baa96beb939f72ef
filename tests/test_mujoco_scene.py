"""MuJoCo scenes: the exported MJCF loads, classes sit in their geom groups, and mjswarm-scene works."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from helpers import make_layout

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco import GROUND, ROCK, ROVER, TARGET, WALL, build_scene

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_exported_scene_loads_and_keeps_its_classes(rover, tmp_path):
    cfg = EnvConfig(backend="mujoco", num_agents=2)
    cfg.mujoco.rover = rover
    layout = make_layout([[30, 30], [60, 40]], targets=[[10, 10], [80, 80], [50, 20]], obstacles=[[40, 40, 45, 45]])
    scene = build_scene(layout, cfg)
    path = tmp_path / "scene.xml"
    path.write_text(scene.to_xml())
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.ngeom == scene.model.ngeom and model.nu == scene.model.nu
    group = {model.geom(i).name: int(model.geom_group[i]) for i in range(model.ngeom)}
    assert group["ground"] == GROUND and group["rock0"] == ROCK and group["target2"] == TARGET
    assert group["rover1/shell"] == ROVER
    assert all(group[f"wall_{side}"] == WALL for side in ("west", "east", "south", "north"))
    t = model.geom("target0").id
    assert model.geom_contype[t] == 0 and model.geom_conaffinity[t] == 0  # markers are driven through
    # Walls' inner faces are the map edges.
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    east = model.geom("wall_east").id
    assert data.geom_xpos[east, 0] - model.geom_size[east, 0] == pytest.approx(100.0)
    np.testing.assert_allclose(data.xpos[model.body("rover1/rover").id, :2], [60, 40])
    for cam in ("top", "overview", "occupancy", "rover0/chase"):
        assert model.camera(cam).id >= 0


def test_scene_cli_writes_a_loadable_scene(tmp_path):
    out = tmp_path / "scene.xml"
    script = Path(sys.executable).parent / "mjswarm-scene"
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "mjswarm.cli.scene"]
    p = subprocess.run([*cmd, "--config", str(ROOT / "configs/mujoco/diffdrive.yaml"), "--set", "env.num_agents=5",
                        "--seed", "7", "--out", str(out)], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.body("rover4/rover").id > 0 and model.geom("target139").id > 0


def test_scene_cli_reports_bad_config(tmp_path):
    p = subprocess.run([sys.executable, "-m", "mjswarm.cli.scene", "--set", "env.mujoco.rover=tank",
                        "--out", str(tmp_path / "x.xml")], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert p.returncode == 2 and "env.mujoco.rover" in p.stderr


def test_replay_renders_rgb_frames_of_any_state():
    from mjswarm.envs.mujoco.replay import SceneReplay

    cfg = EnvConfig(backend="mujoco", num_agents=2)
    layout = make_layout([[30, 30], [60, 40]], targets=[[50, 50]], obstacles=[[70, 70, 80, 80]])
    replay = SceneReplay(layout, cfg)
    try:
        shown = replay.render("top", 120, 120)
        assert shown.shape == (120, 120, 3) and shown.dtype == np.uint8
        marker = shown[59:62, 59:62].astype(int)  # the marker at the map centre (rows top-down)
        replay.set_state([[32, 30], [60, 42]], np.array([False]))
        hidden = replay.render("top", 120, 120)
        assert np.abs(hidden[59:62, 59:62].astype(int) - marker).sum() > 0  # the collected marker is gone
        assert replay.render(replay.orbit(30.0), 90, 160).shape == (90, 160, 3)
        assert replay.render("rover1/chase", 64, 64).std() > 0
        np.testing.assert_allclose(replay.data.xpos[replay.index.rovers.bodies, :2], [[32, 30], [60, 42]])
    finally:
        replay.close()
