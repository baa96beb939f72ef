"""Terrain on the warp backend (CPU Warp device): each world on its own heightfield, against the mujoco backend's
scenes and physics of the same layouts."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mjswarm.config import load_config
from mjswarm.envs import make_env
from mjswarm.envs.mujoco.scene import build_scene

SETS = ["env.num_envs=4", "env.occupancy_grid=false", "algo.name=ippo", "env.occupancy=raster"]


@pytest.mark.parametrize("config", ["configs/mujoco/slide.yaml", "configs/mujoco/diffdrive.yaml"])
def test_flat_poses_are_what_place_writes(config: str) -> None:
    """``RoverJoints.flat_qpos`` (the warp mirror's rover poses, over worlds, in torch) writes what ``place`` does."""
    import torch
    from helpers import make_layout

    cfg = load_config(config, SETS).env
    starts = [[20.0, 30.0], [50.0, 50.0], [70.0, 20.0]]
    scene = build_scene(make_layout(starts), cfg)
    rovers = scene.index.rovers
    xy, yaw = np.array(starts) + 0.25, np.array([0.3, -2.0, 3.1])
    data = mujoco.MjData(scene.model)
    rovers.place(data, xy, yaw)
    address, value = rovers.flat_qpos(xy, yaw)
    np.testing.assert_array_equal(data.qpos[address], value)
    _, batched = rovers.flat_qpos(torch.as_tensor(np.stack([xy, xy])), torch.as_tensor(np.stack([yaw, yaw])),
                                  torch.as_tensor(rovers.home))
    np.testing.assert_allclose(batched.numpy(), np.stack([value, value]), rtol=0, atol=1e-15)


pytest.importorskip("mujoco_warp")


def _pair(config: str, sets: list[str] = SETS):
    mujoco_env = make_env(load_config(config, sets).env)
    warp_env = make_env(load_config(config, [*sets, "env.backend=warp"]).env)
    return mujoco_env, warp_env


@pytest.mark.slow
def test_each_world_stands_on_the_mujoco_scene_of_its_layout() -> None:
    """After a reset every world's heightfield (elevation data, size), its ground geom, walls, rocks and markers and
    its rovers' start state are those of the mujoco backend's compiled scene of the same layout, to float32."""
    mujoco_env, warp_env = _pair("configs/mujoco/diffdrive_terrain.yaml")
    mujoco_env.reset(7), warp_env.reset(7)
    m, d = warp_env.model, warp_env.data
    elevation, hsize, adr = m.hfield_data.numpy(), m.hfield_size.numpy(), warp_env.host_model.hfield_adr
    xpos, size, aabb, rbound = d.geom_xpos.numpy(), m.geom_size.numpy(), m.geom_aabb.numpy(), m.geom_rbound.numpy()
    qpos = d.qpos.numpy()
    assert len(set(adr.tolist())) == warp_env.num_envs
    for i, world in enumerate(mujoco_env.worlds):
        ref, index = world.model, world.index
        count = ref.hfield_nrow[0] * ref.hfield_ncol[0]
        np.testing.assert_array_equal(elevation[adr[i]:adr[i] + count], ref.hfield_data.astype(np.float32))
        np.testing.assert_allclose(hsize[i], ref.hfield_size[0], rtol=1e-6)
        layout = warp_env.layouts[i]
        geoms = np.concatenate([[ref.geom("ground").id], index.walls, index.rocks[:len(layout.obstacles)],
                                index.targets[:len(layout.targets)]])
        assert np.array_equal(geoms, np.concatenate([[warp_env.host_model.geom("ground").id], warp_env.index.walls,
                                                     warp_env.rocks[:len(layout.obstacles)],
                                                     warp_env.markers[:len(layout.targets)]]))
        np.testing.assert_allclose(xpos[i, geoms], world.data.geom_xpos[geoms], atol=2e-5)
        np.testing.assert_allclose(size[i, geoms], ref.geom_size[geoms], atol=2e-5)
        np.testing.assert_allclose(aabb[i, geoms].reshape(len(geoms), 6), ref.geom_aabb[geoms], atol=2e-5)
        np.testing.assert_allclose(rbound[i, geoms], ref.geom_rbound[geoms], atol=2e-5)
        np.testing.assert_allclose(qpos[i], world.data.qpos, atol=2e-5)  # rovers tilted onto their own slopes


@pytest.mark.slow
@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_warp_on_terrain_follows_the_mujoco_backend(rover: str) -> None:
    """The same layouts, terrains and actions on both backends: the same start, LIDAR and targets collected.

    The slide rover stays within 0.05 m of its mujoco twin over 3 guidance steps, every beam within 0.01. The
    diffdrive rover on rough ground parts further: Warp's heightfield collider is its own, and MuJoCo itself is
    sometimes chaotic there (``scripts/warp_terrain_gap.py``: nudging the mujoco backend's start poses by float32
    rounding moved 2 free rover-copies of 644 by more than 5 cm, one by 0.38 m, within 3 steps). Held here to a
    1 cm median gap, 90% of the rovers that touched no rock or wall within 0.05 m, and the beams of rovers within
    1 cm of their twins."""
    config = "configs/mujoco/terrain.yaml" if rover == "slide" else "configs/mujoco/diffdrive_terrain.yaml"
    mujoco_env, warp_env = _pair(config)
    om, ow = mujoco_env.reset(3), warp_env.reset(3)
    np.testing.assert_array_equal(mujoco_env.positions, warp_env.positions)
    np.testing.assert_allclose(ow.lidar, om.lidar, atol=0.01)
    rng = np.random.default_rng(0)
    touched = np.zeros((4, 7), dtype=bool)
    for _ in range(3):
        actions = rng.uniform(-1, 1, (4, 7, 2))
        rm, rw = mujoco_env.step(actions), warp_env.step(actions)
        touched |= rm.info["collided"] | rw.info["collided"]
        gap = np.linalg.norm(warp_env.positions - mujoco_env.positions, axis=-1)
        if rover == "slide":
            assert gap.max() <= 0.05
            np.testing.assert_allclose(rw.obs.lidar, rm.obs.lidar, atol=0.01)
        else:
            assert np.median(gap) < 0.01 and (gap[~touched] <= 0.05).mean() >= 0.9, gap
            off = np.abs(rw.obs.lidar - rm.obs.lidar)[gap < 0.01] > 0.01
            assert off.mean() <= 0.005, f"{off.sum()} of {off.size} beams of rovers within 1 cm differ by > 0.01"
        np.testing.assert_array_equal(warp_env.targets_alive, mujoco_env.targets_alive)
    for env in (mujoco_env, warp_env):
        env.close()


@pytest.mark.slow
def test_the_mast_plane_reads_what_the_mujoco_backends_does() -> None:
    """``env.mujoco.terrain.lidar=mast_plane`` on warp casts in the physics' worlds, heightfield in the obstacle
    channel, from ``beam_height`` above each rover's ground: the same scans as the mujoco backend's mast plane at a
    reset and over 3 guidance steps of the slide rover (within 0.01 per beam), terrain read as obstacle included."""
    sets = [*SETS, "env.mujoco.terrain.lidar=mast_plane", "env.mujoco.terrain.hill_height=1.5"]
    mujoco_env, warp_env = _pair("configs/mujoco/terrain.yaml", sets)
    assert warp_env.mirror is None
    om, ow = mujoco_env.reset(5), warp_env.reset(5)
    np.testing.assert_allclose(ow.lidar, om.lidar, atol=0.01)
    flat = make_env(load_config("configs/mujoco/terrain.yaml", SETS).env)  # the ground-relative scan, same poses
    hills = np.abs(flat.reset(5).lidar - om.lidar) > 0.01
    assert hills.any(), "no beam reads the terrain: the test would not see the heightfield missing"
    rng = np.random.default_rng(1)
    for _ in range(3):
        actions = rng.uniform(-1, 1, (4, 7, 2))
        rm, rw = mujoco_env.step(actions), warp_env.step(actions)
        assert np.linalg.norm(warp_env.positions - mujoco_env.positions, axis=-1).max() <= 0.05
        np.testing.assert_allclose(rw.obs.lidar, rm.obs.lidar, atol=0.01)
        np.testing.assert_array_equal(warp_env.targets_alive, mujoco_env.targets_alive)
    for env in (mujoco_env, warp_env, flat):
        env.close()


@pytest.mark.slow
def test_the_gap_script_runs(tmp_path, monkeypatch) -> None:
    """scripts/warp_terrain_gap.py on a tiny budget: the JSON read back holds a row per rung asked for."""
    import json
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "scripts"))
    import warp_terrain_gap

    out = tmp_path / "gap.json"
    argv = ["--out", str(out), "--rungs", "terrain", "--seeds", "1", "--steps", "1", "--nudges", "1"]
    assert warp_terrain_gap.main(argv) == 0
    data = json.loads(out.read_text())
    row = data["rungs"]["terrain"]
    assert row["rovers"] + row["touched_excluded"] == 28 and row["warp_gap_m"]["p100"] < 0.05
    assert len(data["table"]) == 3
