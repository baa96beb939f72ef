"""Layouts: generators, reachability, JSON round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjswarm.envs.kinematic import KinematicSwarmEnv
from mjswarm.layout import Layout, LayoutConfig, LayoutGenerator, reachable_targets, rect_disc_overlap
from tests.helpers import make_layout, small_env_config


def test_fixed_layout_has_thesis_counts_and_a_ring():
    gen = LayoutGenerator(LayoutConfig(), num_agents=7, rover_radius=1.05)
    lay = gen.sample(np.random.default_rng(0))
    assert lay.agents.shape == (7, 2) and lay.targets.shape == (140, 2) and lay.obstacles.shape == (15, 4)
    np.testing.assert_allclose(np.linalg.norm(lay.agents - 50.0, axis=1), 10.0)
    gaps = np.linalg.norm(lay.agents - np.roll(lay.agents, 1, axis=0), axis=1)
    np.testing.assert_allclose(gaps, 2 * 10 * math.sin(math.pi / 7))
    np.testing.assert_allclose(lay.obstacles[:, 2:] - lay.obstacles[:, :2], 5.0)
    assert (lay.obstacles[:, :2] >= 0).all() and (lay.obstacles[:, 2:] <= 100).all()
    assert not rect_disc_overlap(lay.obstacles, lay.agents, 1.05).any()


def test_fixed_mode_reuses_its_layout_and_seed_changes_it():
    gen = LayoutGenerator(LayoutConfig(seed=3), 7, 1.05)
    a, b = gen.sample(np.random.default_rng(1)), gen.sample(np.random.default_rng(2))
    np.testing.assert_array_equal(a.targets, b.targets)
    c = LayoutGenerator(LayoutConfig(seed=4), 7, 1.05).sample(np.random.default_rng(1))
    assert not np.array_equal(a.targets, c.targets)


def test_rich_mode_new_layouts_keep_centre_rocks_and_rotate_ring():
    cfg = LayoutConfig(mode="rich", obstacle_count_range=(10, 20), num_center_obstacles=3)
    gen = LayoutGenerator(cfg, 7, 1.05)
    rng = np.random.default_rng(0)
    lays = [gen.sample(rng) for _ in range(20)]
    counts = {len(lay.obstacles) for lay in lays}
    assert len(counts) > 3 and min(counts) >= 10 and max(counts) <= 20
    for lay in lays:
        np.testing.assert_array_equal(lay.obstacles[:3], lays[0].obstacles[:3])
        assert not rect_disc_overlap(lay.obstacles, lay.agents, 1.05).any()
        assert (lay.obstacles[:, :2] >= 0).all() and (lay.obstacles[:, 2:] <= 100).all()
    assert not np.array_equal(lays[0].targets, lays[1].targets)
    assert not np.allclose(lays[0].agents, lays[1].agents)
    centres = (lays[0].obstacles[:3, :2] + lays[0].obstacles[:3, 2:]) / 2
    assert (np.linalg.norm(centres - 50, axis=1) <= 25 + 1e-9).all()


def test_other_seeds_give_other_rich_layouts_same_seed_same():
    cfg = small_env_config(num_agents=7, layout=LayoutConfig(mode="rich"))
    cfg.num_envs = 2
    env = KinematicSwarmEnv(cfg)
    env.reset(1)
    first = [lay.targets.copy() for lay in env.layouts]
    assert not np.array_equal(first[0], first[1])  # each env draws its own
    env.reset(1)
    assert all(np.array_equal(a, lay.targets) for a, lay in zip(first, env.layouts))
    env.reset(2)
    assert not np.array_equal(first[0], env.layouts[0].targets)


def _numpy_rect_disc(rects: np.ndarray, centres: np.ndarray, radius: float) -> np.ndarray:
    """[K, M] rectangle-disc overlap broadcast in NumPy: the reference the compiled tests are held to."""
    cx, cy = centres[None, :, 0], centres[None, :, 1]
    dx = np.maximum(np.maximum(rects[:, None, 0] - cx, 0.0), cx - rects[:, None, 2])
    dy = np.maximum(np.maximum(rects[:, None, 1] - cy, 0.0), cy - rects[:, None, 3])
    return dx * dx + dy * dy < radius * radius


def test_rect_disc_overlap_is_the_numpy_definition() -> None:
    """The compiled pairwise test against the broadcast NumPy formula, on grids that put discs exactly on edges."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        corner = np.round(rng.uniform(0, 50, (12, 2)), 1)
        rects = np.concatenate([corner, corner + np.round(rng.uniform(0, 8, (12, 2)), 1)], axis=1)
        centres = np.round(rng.uniform(0, 60, (200, 2)), 1)
        radius = float(np.round(rng.uniform(0, 3), 1))
        np.testing.assert_array_equal(rect_disc_overlap(rects, centres, radius),
                                      _numpy_rect_disc(rects, centres, radius))
    assert rect_disc_overlap(np.zeros((0, 4)), centres, 1.0).shape == (0, 200)


def test_reachability():
    lay = make_layout([[50, 50]], targets=[[22.5, 22.5], [20.5, 22.5], [19.5, 22.5], [0.2, 50], [50, 50]],
                      obstacles=[[20, 20, 25, 25]])
    # Deep inside the rock: no; 0.5 inside the face: a rover at 18.95 is 1.55 away -> no;
    # 0.5 outside the face: a rover at 18.95 is 0.55 away -> yes; 0.2 from the map edge: yes.
    assert reachable_targets(lay, 1.05, 1.0).tolist() == [False, False, True, True, True]


def test_json_round_trip(tmp_path):
    lay = LayoutGenerator(LayoutConfig(), 7, 1.05).sample(np.random.default_rng(0))
    path = tmp_path / "layout.json"
    lay.save(path)
    back = Layout.load(path)
    assert back.map_size == lay.map_size
    for name in ("agents", "targets", "obstacles"):
        np.testing.assert_array_equal(getattr(back, name), getattr(lay, name))
    # The loaded file drives a fixed-mode env exactly.
    cfg = small_env_config(num_agents=7, layout=LayoutConfig(file=str(path)))
    env = KinematicSwarmEnv(cfg)
    env.reset(0)
    np.testing.assert_array_equal(env.layouts[0].targets, lay.targets)


def test_bad_layout_data():
    with pytest.raises(ValueError, match="xmin < xmax"):
        Layout((10, 10), [[1, 1]], [], [[5, 5, 4, 6]])
    with pytest.raises(ValueError, match="lacks"):
        Layout.from_dict({"map_size": [10, 10]})


def test_reachable_targets_is_the_sampled_definition() -> None:
    """The compiled search (first legal sample, then the next target) answers what testing every sample of the
    polar grid against every rock in NumPy answers, on rich layouts with many blocked targets."""
    from mjswarm.layout import _disc_samples

    cfg = LayoutConfig(mode="rich", num_obstacles=60)
    gen = LayoutGenerator(cfg, num_agents=7, rover_radius=1.05)
    rng = np.random.default_rng(5)
    blocked = 0
    for _ in range(20):
        lay = gen.sample(rng)
        for rover_radius, target_radius in ((1.05, 1.0), (2.5, 0.5), (0.3, 2.0)):
            pts = lay.targets[:, None, :] + _disc_samples(target_radius)[None]  # [T, S, 2]
            flat = pts.reshape(-1, 2)
            w, h = lay.map_size
            legal = ((flat[:, 0] >= rover_radius) & (flat[:, 0] <= w - rover_radius)
                     & (flat[:, 1] >= rover_radius) & (flat[:, 1] <= h - rover_radius))
            legal &= ~_numpy_rect_disc(lay.obstacles, flat, rover_radius).any(axis=0)
            expected = legal.reshape(pts.shape[:2]).any(axis=1)
            np.testing.assert_array_equal(reachable_targets(lay, rover_radius, target_radius), expected)
            blocked += int((~expected).sum())
    assert blocked > 100
