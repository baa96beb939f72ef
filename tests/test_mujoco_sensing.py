"""MuJoCo sensing against the analytic references: ray-cast LIDAR and rendered (EGL) occupancy."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import make_layout

from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.layout import Layout, LayoutGenerator, rect_disc_overlap


def config(backend: str, occupancy: str = "raster", rover: str = "slide") -> EnvConfig:
    cfg = EnvConfig(backend=backend, num_envs=1, num_agents=7, occupancy=occupancy)
    cfg.layout.mode = "rich"
    cfg.mujoco.rover = rover
    return cfg


def legal_positions(layout: Layout, rng: np.random.Generator, radius: float, n: int) -> np.ndarray:
    """Random rover centres inside the map and off every rock (where a rover can be)."""
    out = []
    while len(out) < n:
        p = rng.uniform(radius, 100 - radius, 2)
        if not rect_disc_overlap(layout.obstacles, p[None], radius).any():
            out.append(p)
    return np.array(out)


@pytest.fixture(scope="module")
def envs():
    pair = {}
    for name in ("kinematic", "mujoco"):
        pair[name] = make_env(config(name, "rendered" if name == "mujoco" else "raster"))
    yield pair
    for env in pair.values():
        env.close()


@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_lidar_matches_the_analytic_scan(rover):
    kin = make_env(config("kinematic"))
    mj = make_env(config("mujoco", rover=rover))
    gen = LayoutGenerator(kin.cfg.layout, 7, kin.cfg.rover_radius)
    rng = np.random.default_rng(3)
    close = []
    try:
        for trial in range(8):
            layout = gen.sample(np.random.default_rng(trial))
            layout = layout.with_agents(legal_positions(layout, rng, kin.cfg.rover_radius, 7))
            kin.set_layout(0, layout)
            mj.set_layout(0, layout)
            a, b = mj.observe().lidar, kin.observe().lidar
            close.append(np.abs(a - b) <= 0.01)
    finally:
        kin.close()
        mj.close()
    share = np.mean(close)
    assert share >= 0.99, f"only {share:.4f} of beams agree within 0.01"
    # Every channel sees something somewhere, so the agreement is not all empty beams.
    assert (np.concatenate([c.reshape(-1, 3, 36) for c in close]).mean(axis=(0, 2)) >= 0.98).all()


def iou(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a.astype(bool), b.astype(bool)
    return float((a & b).sum() / max((a | b).sum(), 1))


def test_rendered_occupancy_matches_the_raster(envs):
    kin, mj = envs["kinematic"], envs["mujoco"]
    gen = LayoutGenerator(kin.cfg.layout, 7, kin.cfg.rover_radius)
    rng = np.random.default_rng(5)
    scores = []
    for trial in range(3):
        layout = gen.sample(np.random.default_rng(100 + trial))
        layout = layout.with_agents(legal_positions(layout, rng, kin.cfg.rover_radius, 7))
        kin.set_layout(0, layout)
        mj.set_layout(0, layout)
        a, b = mj.observe().grid[0], kin.observe().grid[0]
        assert a.shape == b.shape == (3, 100, 100) and a.dtype == np.uint8
        scores.append([iou(a[c], b[c]) for c in range(3)])
    scores = np.array(scores)
    assert (scores >= 0.9).all(), f"IoU per trial and channel (agents, targets, rocks): {scores.round(3)}"


def test_collected_marker_vanishes_from_rays_and_images(envs):
    mj = envs["mujoco"]
    target = [51.5, 50.0]
    layout = make_layout([[50.0, 50.0]] + [[10.0 + 10 * k, 90.0] for k in range(6)],
                         targets=[target, [5.0, 5.0]])
    mj.set_layout(0, layout)
    obs = mj.observe()
    beam0 = obs.lidar[0, 0, 36]  # targets channel, beam along +x
    assert beam0 < 0.05  # the marker's near face is 0.5 m away
    cell = (50, 51)  # row = y, column = x
    assert obs.grid[0, 1][cell] == 1
    r = mj.step(np.array([[[1.5, 0.0]] + [[0.0, 0.0]] * 6]))
    assert r.info["found"][0, 0] == 1
    after = r.obs
    assert after.lidar[0, 0, 36:72].min() == 1.0  # the other marker is out of range
    assert after.grid[0, 1][45:56, 45:58].sum() == 0
    assert after.grid[0, 1][3:8, 3:8].sum() > 0  # the other marker is still drawn


def full_scene_scan(lidar, model, data, bodies: np.ndarray, positions: np.ndarray, ground=None) -> np.ndarray:
    """The LIDAR cast in the whole scene, every channel in one model (what the channel models replace)."""
    from mjswarm.sensing.mujoco_lidar import RayChannel

    channel = RayChannel(model, data, bodies)
    return lidar.scan([channel] * 3, positions, ground)


def setting_config(setting: str, num_envs: int = 1) -> EnvConfig:
    """A MuJoCo config per sensing setting: the slide or diffdrive rover on flat ground, or the slide rover on
    terrain with the LIDAR rule of that name (mast_plane, ground_relative)."""
    cfg = config("mujoco", rover="diffdrive" if setting == "diffdrive" else "slide")
    cfg.num_envs = num_envs
    if setting in ("mast_plane", "ground_relative"):
        cfg.mujoco.world = "terrain"
        cfg.mujoco.terrain.lidar = setting
    return cfg


@pytest.mark.parametrize("setting", ["slide", "diffdrive", "mast_plane", "ground_relative"])
def test_channel_models_hit_what_the_full_scene_hits(setting):
    """Every beam's raw hit distance in the channel models (ray_scene.py) equals the full scene's, with rovers
    driven around, markers collected, on terrain with either LIDAR mode."""
    env = make_env(setting_config(setting))
    rng = np.random.default_rng(5)
    try:
        env.reset(seed=11)
        compared = hits = 0
        for _ in range(12):
            env.step(rng.uniform(-2, 2, (1, 7, 2)))
            world, p = env.worlds[0], env.positions[0]
            view = world.lidar_view(p)
            split = env.lidar.scan(view.channels, p, view.ground, view.pose)
            if world.mirror is not None:  # ground_relative: the flat mirror, posed by lidar_view
                whole = full_scene_scan(env.lidar, world.mirror.model, world._mirror_data,
                                        world.mirror.index.rovers.bodies, p)
            else:
                whole = full_scene_scan(env.lidar, world.model, world.data, world.index.rovers.bodies, p, view.ground)
            near = whole <= env.lidar.max_range  # beyond the range MuJoCo may report walls; encode_lidar clips them
            assert np.array_equal(np.where(near, whole, np.inf), np.where(split <= env.lidar.max_range, split, np.inf))
            compared += near.size
            hits += near.sum(axis=(0, 2))
        assert env.targets_alive[0].sum() < env.targets_alive.shape[1]  # markers were collected on the way
        assert (hits > 0).all(), hits  # every channel hit something
    finally:
        env.close()


def bindings_scan(lidar, channels, positions: np.ndarray, ground=None) -> np.ndarray:
    """The scan as Python would make it: one ``mujoco.mj_multiRay`` binding call per rover and channel, no cull."""
    import mujoco

    n, b = len(positions), lidar.num_beams
    dist, geomid = np.empty((n, 3, b)), np.empty((n, 3, b), dtype=np.int32)
    for i in range(n):
        pnt = np.array([*positions[i], lidar.beam_height + (0.0 if ground is None else ground[i])])
        for c, ch in enumerate(channels):
            model, data, exclude = ch.model, ch.data, ch.exclude
            mujoco.mj_multiRay(model, data, pnt, lidar._vec, lidar.channel_groups[c], 1, int(exclude[i]),
                               geomid[i, c], dist[i, c], None, b, lidar.max_range)
    return np.where(geomid >= 0, dist, np.inf)


@pytest.mark.parametrize("setting", ["slide", "diffdrive", "mast_plane", "ground_relative"])
def test_native_casts_equal_the_bindings(setting):
    """native_rays' compiled casts of a whole batch (culls included) read what MuJoCo's Python bindings read, beam
    for beam, in every world, with rovers driven around and markers collected."""
    env = make_env(setting_config(setting, num_envs=3))
    rng = np.random.default_rng(6)
    try:
        env.reset(seed=12)
        culled = 0
        for _ in range(8):
            env.step(rng.uniform(-2, 2, (3, 7, 2)))
            batch = env._scan_lidar()
            for i, world in enumerate(env.worlds):
                view = world.lidar_view(env.positions[i])
                expected = bindings_scan(env.lidar, view.channels, env.positions[i], view.ground)
                assert np.array_equal(batch[i], expected)
                # beams from anywhere on the map: origins far from every rover skip their rover-channel cast
                spread = legal_positions(env.layouts[i], rng, env.cfg.rover_radius, 7)
                ground = None if view.ground is None else world.terrain.height_at(spread)
                expected = bindings_scan(env.lidar, view.channels, spread, ground)
                assert np.array_equal(env.lidar.scan(view.channels, spread, ground), expected)
                culled += np.isinf(expected[:, 0]).all(axis=1).sum()
        assert culled > 0
    finally:
        env.close()
