"""LIDAR against hand-computed scenes and a brute-force reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mjswarm.envs.kinematic import KinematicSwarmEnv
from mjswarm.sensing.lidar import beam_directions, encode_lidar, ray_discs, ray_rects, ray_walls
from tests.helpers import make_layout, small_env_config

B, RANGE = 36, 20.0


def scan(agents, targets=(), obstacles=(), occlusion=False, num_agents=None):
    cfg = small_env_config(num_agents=num_agents or len(agents), lidar_occlusion=occlusion)
    env = KinematicSwarmEnv(cfg)
    env.set_layout(0, make_layout(agents, targets, obstacles))
    lidar = env.observe().lidar[0]
    return lidar.reshape(len(agents), 3, B)  # [N, channel, beam]


def test_beam_directions_start_at_plus_x_counter_clockwise():
    d = beam_directions(4)
    np.testing.assert_allclose(d, [[1, 0], [0, 1], [-1, 0], [0, -1]], atol=1e-12)


def test_disc_agent_hit_on_beam_zero():
    # Rover 1 (radius 1.05) is 5 m along +x: beam 0 hits its near face at 3.95 m.
    s = scan([[50, 50], [55, 50]])
    assert s[0, 0, 0] == pytest.approx(3.95 / RANGE, abs=1e-6)
    assert s[1, 0, 18] == pytest.approx(3.95 / RANGE, abs=1e-6)  # and rover 1 sees rover 0 behind it
    assert np.all(s[0, 0, 3:34] == 1.0)  # nothing else in the agents channel
    assert np.all(s[0, 1] == 1.0)  # no targets


def test_own_disc_is_excluded():
    s = scan([[50, 50]])
    assert np.all(s[0, 0] == 1.0)


def test_target_disc_straight_up():
    s = scan([[50, 50]], targets=[[50, 58]])
    assert s[0, 1, 9] == pytest.approx(7.0 / RANGE, abs=1e-6)
    assert np.sum(s[0, 1] < 1.0) == 1


def test_rectangle_face():
    s = scan([[50, 50]], obstacles=[[60, 40, 65, 60]])
    assert s[0, 2, 0] == pytest.approx(10.0 / RANGE, abs=1e-6)
    # beam 2 (20 deg) hits the face x=60 at 10 / cos(20 deg) = 10.64 m (y = 53.6 < 60)
    assert s[0, 2, 2] == pytest.approx(10.0 / math.cos(math.radians(20)) / RANGE, abs=1e-6)


def test_wall_and_nothing_in_range():
    s = scan([[90, 50]])
    assert s[0, 2, 0] == pytest.approx(10.0 / RANGE, abs=1e-6)  # east wall at x = 100
    assert s[0, 2, 18] == 1.0  # west wall 90 m away: out of range
    far = scan([[50, 50]])
    assert np.all(far == 1.0)


def test_beam_at_the_seam():
    # Target straddling the 0/360 seam at bearing -5 deg, 8 m away: beams 35 and 0 both hit.
    d, a = 8.0, math.radians(-5)
    s = scan([[50, 50]], targets=[[50 + d * math.cos(a), 50 + d * math.sin(a)]])
    expected = d * math.cos(math.radians(5)) - math.sqrt(1 - (d * math.sin(math.radians(5))) ** 2)
    assert s[0, 1, 0] == pytest.approx(expected / RANGE, abs=1e-6)
    assert s[0, 1, 35] == pytest.approx(expected / RANGE, abs=1e-6)
    assert np.sum(s[0, 1] < 1.0) == 2


@pytest.mark.parametrize("occlusion", [False, True])
def test_occlusion_switch(occlusion):
    # A target 5 m along +x in front of a rock face at 10 m.
    s = scan([[50, 50]], targets=[[55, 50]], obstacles=[[60, 45, 65, 55]], occlusion=occlusion)
    assert s[0, 1, 0] == pytest.approx(4.0 / RANGE, abs=1e-6)
    if occlusion:
        assert s[0, 2, 0] == 1.0
    else:
        assert s[0, 2, 0] == pytest.approx(10.0 / RANGE, abs=1e-6)


def test_encode_lidar_clips_to_range_and_flattens():
    d = np.array([[[1.0, 30.0], [np.inf, 10.0], [5.0, 0.0]]])
    out = encode_lidar(d, 20.0, occlusion=False)
    np.testing.assert_allclose(out, [[0.05, 1.0, 1.0, 0.5, 0.25, 0.0]])
    assert out.dtype == np.float32


def _reference_disc(o, u, c, r):
    rel = c - o
    b = rel @ u
    disc = b * b - (rel @ rel - r * r)
    if disc < 0:
        return math.inf
    for t in (b - math.sqrt(disc), b + math.sqrt(disc)):
        if t >= 0:
            return t
    return math.inf


def _reference_rect(o, u, rect):
    best = math.inf
    # Exact: intersect the ray with each edge segment.
    x0, y0, x1, y1 = rect
    for (ax, ay), (bx, by) in [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))]:
        e = np.array([bx - ax, by - ay])
        den = u[0] * (-e[1]) - u[1] * (-e[0])
        if abs(den) < 1e-15:
            continue
        rhs = np.array([ax, ay]) - o
        t = (rhs[0] * (-e[1]) - rhs[1] * (-e[0])) / den
        s = (u[0] * rhs[1] - u[1] * rhs[0]) / den
        if t >= 0 and -1e-12 <= s <= 1 + 1e-12:
            best = min(best, t)
    return best


def test_vectorised_casting_matches_brute_force_reference():
    rng = np.random.default_rng(3)
    dirs = beam_directions(B)
    origins = rng.uniform(10, 90, size=(12, 2))
    centres = rng.uniform(0, 100, size=(12, 60, 2))
    valid = rng.uniform(size=(12, 60)) < 0.8
    got = ray_discs(origins, dirs, centres, 1.3, valid, RANGE)
    rects_lo = rng.uniform(0, 95, size=(12, 10, 2))
    rects = np.concatenate([rects_lo, rects_lo + rng.uniform(0.5, 6, size=(12, 10, 2))], axis=-1)
    rvalid = rng.uniform(size=(12, 10)) < 0.9
    got_r = ray_rects(origins, dirs, rects, rvalid, RANGE)
    walls = ray_walls(origins, dirs, (100.0, 100.0))
    for m in range(12):
        for b in range(B):
            ref = min([_reference_disc(origins[m], dirs[b], centres[m, k], 1.3) for k in range(60) if valid[m, k]],
                      default=math.inf)
            ref = ref if ref < RANGE + 1.3 else math.inf
            assert min(got[m, b], RANGE) == pytest.approx(min(ref, RANGE), abs=1e-9)
            rref = min([_reference_rect(origins[m], dirs[b], rects[m, k]) for k in range(10) if rvalid[m, k]],
                       default=math.inf)
            assert min(got_r[m, b], RANGE) == pytest.approx(min(rref, RANGE), abs=1e-9)
            wref = _reference_rect(origins[m], dirs[b], (0, 0, 100, 100))
            assert walls[m, b] == pytest.approx(wref, abs=1e-9)


def test_ray_from_inside_a_disc_reports_its_exit():
    dirs = beam_directions(4)
    got = ray_discs(np.array([[0.0, 0.0]]), dirs, np.array([[[0.5, 0.0]]]), 1.0, np.array([[True]]), RANGE)
    np.testing.assert_allclose(got[0], [1.5, math.sqrt(0.75), 0.5, math.sqrt(0.75)], atol=1e-12)
