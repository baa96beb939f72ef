"""The terrain rung (env.mujoco.world=terrain): generation, scenes, rovers, LIDAR rules, occupancy, health.

The flat-world reference (tests/data/flat_slide_reference.npz) was recorded before the terrain rung
existed; rerun this file as a script (``python tests/test_mujoco_terrain.py``) to record it anew after
a deliberate change of the flat world.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from helpers import make_layout

from mjswarm.config import ConfigError, load_config
from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco import scene as scene_module
from mjswarm.envs.mujoco.ground import SINK
from mjswarm.envs.mujoco.scene import build_scene
from mjswarm.envs.terrain import Terrain, generate_terrain, surface_height
from mjswarm.envs.terrain_config import TerrainConfig
from mjswarm.layout import LayoutConfig, LayoutGenerator

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "flat_slide_reference.npz"
FAR = [[95.0, 5.0]]


def layouts(count: int, num_agents: int = 7) -> list:
    gen = LayoutGenerator(LayoutConfig(mode="rich"), num_agents, 1.05)
    return [gen.sample(np.random.default_rng(s)) for s in range(count)]


def terrain_config(rover: str = "slide", num_agents: int = 7, occupancy: str = "raster", **terrain) -> EnvConfig:
    cfg = EnvConfig(backend="mujoco", num_envs=1, num_agents=num_agents, occupancy=occupancy)
    cfg.layout.mode = "rich"
    cfg.mujoco.rover = rover
    cfg.mujoco.world = "terrain"
    cfg.mujoco.terrain = dataclasses.replace(cfg.mujoco.terrain, **terrain)
    if rover == "diffdrive":
        cfg.mujoco.guidance_period = 1.5
    return cfg


# ----------------------------------------------------------------- generation
def test_terrain_is_a_function_of_the_layout_and_seed():
    a, b = layouts(2)
    cfg = TerrainConfig()
    ta = generate_terrain(a, cfg)
    np.testing.assert_array_equal(ta.heights, generate_terrain(a, cfg).heights)
    assert not np.array_equal(ta.heights, generate_terrain(b, cfg).heights)
    assert not np.array_equal(ta.heights, generate_terrain(a, TerrainConfig(seed=1)).heights)
    assert ta.heights.shape == (201, 201) and ta.spacing == (0.5, 0.5)


def test_hills_craters_and_roughness_have_their_stated_statistics():
    cfg = TerrainConfig()
    rms, steepest = [], []
    for layout in layouts(4):
        hills = generate_terrain(layout, dataclasses.replace(cfg, crater_density=0, roughness=0))
        assert hills.heights.std() == pytest.approx(cfg.hill_height, rel=0.02)  # spawn zones keep the hills
        gy, gx = np.gradient(hills.heights, 0.5)
        rms.append(np.sqrt((gx**2 + gy**2).mean()))
        craters = generate_terrain(layout, dataclasses.replace(cfg, hill_height=0, roughness=0))
        depth = cfg.crater_depth * np.array(cfg.crater_radius)
        assert -depth[1] <= craters.low <= -0.5 * depth[0]  # at least one bowl, none deeper than the largest
        assert craters.high <= 2 * cfg.crater_rim * depth[1]  # where two rims overlap at most
        rim = np.degrees(np.arctan(2 * cfg.crater_depth * (1 + cfg.crater_rim)))
        assert craters.slopes().max() <= rim + 3.0  # overlapping craters add a little
        rough = generate_terrain(layout, dataclasses.replace(cfg, hill_height=0, crater_density=0))
        assert 0.8 * cfg.roughness <= rough.heights.std() <= cfg.roughness
        full = generate_terrain(layout, cfg)
        steepest.append(full.slopes())
        # Starts stand on the smooth hills: roughness and craters fade out around them.
        np.testing.assert_allclose(full.height_at(layout.agents), hills.height_at(layout.agents), atol=1e-12)
    expected = 2 * np.pi * cfg.hill_height / cfg.hill_wavelength
    assert np.mean(rms) == pytest.approx(expected, rel=0.25)
    slopes = np.concatenate([s.ravel() for s in steepest])
    assert np.percentile(slopes, 50) < 8 and np.percentile(slopes, 99) < 20 and slopes.max() < 35


def test_height_at_matches_mujoco_heightfield():
    layout = layouts(1)[0]
    scene = build_scene(layout, terrain_config())
    model, data = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(0)
    pts = rng.uniform(1, 99, (200, 2))
    geomid = np.zeros(1, dtype=np.int32)
    ground = np.zeros(6, dtype=np.uint8)
    ground[0] = 1
    hits = [20.0 - mujoco.mj_ray(model, data, np.array([x, y, 20.0]), np.array([0, 0, -1.0]), ground, 1, -1, geomid,
                                 None) for x, y in pts]
    np.testing.assert_allclose(hits, scene.terrain.height_at(pts), atol=1e-4)


def test_surface_height_over_worlds_is_each_terrains_height_at():
    """The batched form (one grid per world, NumPy and torch: the warp mast plane's) reads each world's own ground
    exactly as its ``Terrain.height_at``, points off the map clamped to its edge."""
    import torch

    terrains = [generate_terrain(layout, terrain_config().mujoco.terrain) for layout in layouts(3)]
    heights = np.stack([t.heights for t in terrains])
    xy = np.random.default_rng(1).uniform(-5, 105, (3, 50, 2))
    expected = np.stack([t.height_at(xy[i]) for i, t in enumerate(terrains)])
    np.testing.assert_array_equal(surface_height(heights, terrains[0].spacing, xy), expected)
    on_torch = surface_height(torch.as_tensor(heights), terrains[0].spacing, torch.as_tensor(xy))
    np.testing.assert_array_equal(on_torch.numpy(), expected)
    assert len({float(t.heights.std()) for t in terrains}) == 3  # three different grounds


@pytest.mark.parametrize("setting, field", [
    ("env.mujoco.world=mars", "env.mujoco.world: 'mars' is not one of ['flat', 'terrain']"),
    ("env.mujoco.terrain.crater_depth=0.4", "env.mujoco.terrain.crater_depth"),
    ("env.mujoco.terrain.hill_height=5", "env.mujoco.terrain.hill_height"),
    ("env.mujoco.terrain.resolution=0", "env.mujoco.terrain.resolution"),
    ("env.mujoco.terrain.crater_radius=[5,2]", "env.mujoco.terrain.crater_radius"),
    ("env.mujoco.terrain.lidar=sonar", "'ground_relative', 'mast_plane'"),
])
def test_bad_terrain_settings_name_their_field(setting, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.").replace("[", r"\[").replace("]", r"\]")):
        load_config(None, ["env.backend=mujoco", setting])


# ----------------------------------------------------------------- scenes
@pytest.mark.parametrize("mode", ["fixed", "rich", "file"])
def test_every_layout_mode_builds_a_terrain_scene(mode, tmp_path):
    cfg = terrain_config(num_agents=3)
    cfg.layout.mode = "rich" if mode == "rich" else "fixed"
    if mode == "file":
        path = tmp_path / "layout.json"
        layouts(1, 3)[0].save(path)
        cfg.layout.file = str(path)
    env = make_env(cfg)
    try:
        env.reset(seed=0)
        world = env.worlds[0]
        assert world.model.nhfield == 1 and world.model.geom("ground").type == mujoco.mjtGeom.mjGEOM_HFIELD
        expected = generate_terrain(env.layouts[0], cfg.mujoco.terrain)  # the layout's own terrain, every time
        np.testing.assert_array_equal(world.terrain.heights, expected.heights)
        r = env.step(np.zeros((1, 3, 2)))
        assert not r.info["physics_reset"].any()
    finally:
        env.close()


@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_rocks_markers_walls_and_rovers_stand_on_the_terrain(rover, tmp_path):
    layout = layouts(1)[0]
    cfg = terrain_config(rover)
    scene = build_scene(layout, cfg)
    terrain, model = scene.terrain, scene.model
    data = mujoco.MjData(model)
    scene.index.rovers.place(data, layout.agents, np.zeros(7))
    mujoco.mj_forward(model, data)
    for k, (x0, y0, x1, y1) in enumerate(layout.obstacles):
        g = model.geom(f"rock{k}").id
        low, high = terrain.span(np.array([x0, y0]), np.array([x1, y1]))
        z, half = data.geom_xpos[g, 2], model.geom_size[g, 2]
        assert z - half == pytest.approx(low - SINK) and z + half == pytest.approx(high + cfg.mujoco.rock_height)
        np.testing.assert_allclose(data.geom_xpos[g, :2], [(x0 + x1) / 2, (y0 + y1) / 2])
    for t in range(len(layout.targets)):
        g = model.geom(f"target{t}").id
        ground = terrain.height_at(layout.targets[t])
        assert data.geom_xpos[g, 2] - model.geom_size[g, 1] < ground < data.geom_xpos[g, 2] + model.geom_size[g, 1]
    wall = model.geom("wall_east").id
    assert data.geom_xpos[wall, 2] + model.geom_size[wall, 2] >= terrain.high + cfg.mujoco.rock_height - 1e-9
    bodies = scene.index.rovers.bodies
    above = data.xpos[bodies, 2] - terrain.height_at(layout.agents)
    np.testing.assert_allclose(data.xpos[bodies, :2], layout.agents, atol=1e-9)
    assert np.all((above > 0.29) & (above < 0.36))  # axle (diffdrive) / centre (slide) at rest height
    # The shells still never touch the ground; the exported MJCF (heightfield included) loads.
    path = tmp_path / "scene.xml"
    path.write_text(scene.to_xml())
    loaded = mujoco.MjModel.from_xml_path(str(path))
    np.testing.assert_allclose(loaded.hfield_data, model.hfield_data, atol=1e-6)


# ----------------------------------------------------------------- rovers
@pytest.mark.parametrize("rover, tolerance", [("slide", 0.1), ("diffdrive", 0.3)])
def test_rover_on_terrain_reaches_its_setpoint_without_resets(rover, tolerance):
    env = make_env(terrain_config(rover, num_agents=2))
    try:
        env.set_layout(0, make_layout([[30, 30], [70, 70]], targets=FAR))
        for action in ([[2.0, 0.0], [0.0, -2.0]], [[0.0, 2.0], [-2.0, 0.0]]):
            setpoint = env.positions[0] + action
            r = env.step(np.array([action]))
            # The diffdrive rover turns first (as on flat ground): a second guidance step to finish the move.
            r = env.step((setpoint - env.positions[0])[None]) if rover == "diffdrive" else r
            assert not r.info["physics_reset"].any(), env.last_unstable_reasons
            assert np.linalg.norm(r.obs.positions[0] - setpoint, axis=1).max() < tolerance
        rng = np.random.default_rng(0)
        for _ in range(10):
            r = env.step(rng.uniform(-2, 2, (1, 2, 2)))
            assert not r.info["physics_reset"].any(), env.last_unstable_reasons
    finally:
        env.close()


def slope(degrees: float) -> Terrain:
    """A plane rising along +x through (50, y, 0)."""
    x = np.linspace(0.0, 100.0, 201)
    return Terrain(np.tile(np.tan(np.radians(degrees)) * (x - 50.0), (201, 1)), (100.0, 100.0))


@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_rovers_rest_and_slip_on_a_slope_without_resets(rover, monkeypatch):
    monkeypatch.setattr(scene_module, "generate_terrain", lambda layout, cfg: slope(15.0))
    env = make_env(terrain_config(rover, num_agents=2))
    try:
        env.set_layout(0, make_layout([[50, 50], [30, 70]], targets=FAR))
        start = env.positions.copy()
        for _ in range(3):
            r = env.step(np.zeros((1, 2, 2)))
            assert not r.info["physics_reset"].any(), env.last_unstable_reasons
        drift = r.obs.positions[0] - start[0]
        # A little downhill, never away. Each step's setpoint is where the rover ended, so the slip adds up:
        # the slide servos settle ~2 cm downhill of it, the diffdrive rover's velocity servos creep ~5 cm per
        # 1.5 s guidance step at rest on 15 degrees.
        assert np.all(drift[:, 0] < 0) and np.abs(drift).max() < (0.1 if rover == "slide" else 0.3)
        world = env.worlds[0]
        up = world.data.xmat[world.index.rovers.bodies, 8]
        if rover == "diffdrive":  # the chassis lies on the slope
            np.testing.assert_allclose(up, np.cos(np.radians(15.0)), atol=0.01)
        else:
            np.testing.assert_allclose(up, 1.0)
    finally:
        env.close()


@pytest.mark.parametrize("rover, fault", [("slide", "sink"), ("diffdrive", "sink"), ("diffdrive", "flip")])
def test_falling_through_or_flipping_resets_the_environment(rover, fault):
    env = make_env(terrain_config(rover, num_agents=2))
    try:
        env.set_layout(0, make_layout([[30, 30], [70, 70]], targets=FAR))
        world = env.worlds[0]
        q = world.index.rovers.qpos[0]
        if fault == "sink":
            world.data.qpos[q + 2] -= 3.0
        else:
            world.data.qpos[q + 2] += 1.0
            world.data.qpos[q + 3:q + 7] = (0.0, 1.0, 0.0, 0.0)  # on its back
        mujoco.mj_forward(world.model, world.data)
        r = env.step(np.zeros((1, 2, 2)))
        assert r.info["physics_reset"][0]
        assert ("fell through the terrain" if fault == "sink" else "tipped over") in env.last_unstable_reasons[0]
        r = env.step(np.zeros((1, 2, 2)))
        assert not r.info["physics_reset"].any()
    finally:
        env.close()


# ----------------------------------------------------------------- sensing
def flat_rollout() -> dict[str, np.ndarray]:
    """The slide rover on the flat world: fixed layout, seed 0, four random steps (the reference)."""
    env = make_env(EnvConfig(backend="mujoco", num_envs=1, num_agents=7, occupancy="rendered"))
    try:
        obs = env.reset(seed=0)
        rng = np.random.default_rng(0)
        out = {"lidar": [obs.lidar], "positions": [obs.positions], "grid": [obs.grid]}
        for _ in range(4):
            r = env.step(rng.uniform(-2, 2, (1, 7, 2)))
            for key in out:
                out[key].append(getattr(r.obs, key))
        return {k: np.stack(v) for k, v in out.items()}
    finally:
        env.close()


def test_flat_world_is_unchanged():
    reference = np.load(REFERENCE)
    now = flat_rollout()
    for key in ("lidar", "positions", "grid"):
        np.testing.assert_allclose(now[key], reference[key], atol=1e-6, err_msg=key)


@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_ground_relative_lidar_reads_what_the_flat_world_reads(rover):
    flat_cfg = terrain_config(rover)
    flat_cfg.mujoco.world = "flat"
    flat, terrain = make_env(flat_cfg), make_env(terrain_config(rover))
    try:
        for layout in layouts(3):
            flat.set_layout(0, layout)
            terrain.set_layout(0, layout)
            a, b = flat.observe().lidar, terrain.observe().lidar
            assert np.isfinite(b).all() and b.min() >= 0 and b.max() <= 1
            np.testing.assert_allclose(a, b, atol=1e-6)
            assert (b < 1).mean() > 0.1  # something in range
    finally:
        flat.close()
        terrain.close()


def hill(peak: float, at: tuple[float, float] = (60.0, 50.0), width: float = 3.0) -> Terrain:
    x = np.linspace(0.0, 100.0, 201)
    r2 = (x[None, :] - at[0]) ** 2 + (x[:, None] - at[1]) ** 2
    return Terrain(peak * np.exp(-r2 / (2 * width**2)), (100.0, 100.0))


@pytest.mark.parametrize("lidar", ["ground_relative", "mast_plane"])
def test_hills_and_rovers_beyond_them_follow_the_documented_rule(lidar, monkeypatch):
    """A rover at (50, 50) looks along +x (beam 0) at a hill around x = 60 with a second rover on top.
    ground_relative: the hill is never seen, the rover on it is (at its planar distance 8.95 m).
    mast_plane: the hill reads as obstacle where it rises through the beam plane (0.4 m above the first
    rover's ground), only when it does, and the rover on its top, above the plane, is not seen."""
    beam = 0.4
    for peak in (0.3, 2.0):
        monkeypatch.setattr(scene_module, "generate_terrain", lambda layout, cfg, p=peak: hill(p, width=4.0))
        env = make_env(terrain_config(num_agents=2, lidar=lidar))
        try:
            env.set_layout(0, make_layout([[50, 50], [60, 50]], targets=FAR))
            lidar_obs = env.observe().lidar[0, 0]
            agents, obstacles = lidar_obs[0], lidar_obs[72]
            if lidar == "ground_relative" or peak < beam:
                assert obstacles == 1.0
            else:
                ground = hill(peak, width=4.0).height_at(np.array([[50.0, 50.0]]))[0]
                expected = 10.0 - 4.0 * np.sqrt(2 * np.log(peak / (ground + beam)))  # where the hill meets the beam
                assert obstacles == pytest.approx(expected / 20.0, abs=0.01)
            if lidar == "ground_relative" or peak < beam:
                assert agents == pytest.approx(8.95 / 20.0, abs=1e-3)
            else:
                assert agents == 1.0
        finally:
            env.close()


@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_rendered_occupancy_on_terrain_matches_the_raster(rover):
    env = make_env(terrain_config(rover, occupancy="rendered"))
    try:
        scores = []
        for layout in layouts(2):
            env.set_layout(0, layout)
            r = env.step(np.random.default_rng(0).uniform(-2, 2, (1, 7, 2)))  # tilted diffdrive chassis
            rendered, raster = r.obs.grid[0], super(type(env), env)._observe_grid()[0]
            scores.append([(rendered[c] & raster[c]).sum() / max((rendered[c] | raster[c]).sum(), 1)
                           for c in range(3)])
        assert (np.array(scores) >= 0.9).all(), np.round(scores, 3)
    finally:
        env.close()


def test_training_runs_on_terrain(tmp_path, monkeypatch, capsys):
    from helpers import TINY_RUN

    from mjswarm.cli.train import main

    monkeypatch.chdir(ROOT)
    out = tmp_path / "run"
    sets = [*TINY_RUN, "env.backend=mujoco", "env.mujoco.world=terrain", "env.occupancy=raster",
            "train.total_samples=240", "train.final_eval_episodes=1", "train.torch_threads=1",
            "train.tensorboard=false", "train.progress=false"]
    assert main(["--config", "configs/default.yaml", "--out", str(out), "--set", *sets]) == 0, capsys.readouterr().err
    rows = (out / "metrics.csv").read_text().strip().splitlines()
    assert len(rows) == 3  # header + 2 iterations
    assert (out / "policy.pt").is_file()


if __name__ == "__main__":
    np.savez_compressed(REFERENCE, **flat_rollout())
    print(f"wrote {REFERENCE}", file=sys.stderr)
