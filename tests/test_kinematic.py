"""The kinematic backend: moves, cancelled moves, collisions, credit, rewards, episode ends."""

from __future__ import annotations

import numpy as np
import pytest

from mjswarm.envs.kinematic import KinematicSwarmEnv
from mjswarm.scenarios.sharing import rewards
from tests.helpers import make_layout, small_env_config


def make_env(agents, targets=((5.0, 95.0),), obstacles=(), **overrides):
    """One env on a hand-made layout; the default far-away target keeps the episode running."""
    cfg = small_env_config(num_agents=len(agents), **overrides)
    env = KinematicSwarmEnv(cfg)
    env.set_layout(0, make_layout(agents, targets, obstacles))
    return env


def act(*per_agent):
    return np.array([per_agent], dtype=float)


def test_free_move_and_clipping():
    env = make_env([[50, 50], [20, 20]])
    r = env.step(act([1.0, -0.5], [5.0, -7.0]))
    np.testing.assert_allclose(r.obs.positions[0], [[51.0, 49.5], [22.0, 18.0]])
    assert not r.info["collided"].any()


def test_move_into_rock_is_cancelled_and_flagged():
    # Rock face at x = 53; a rover of radius 1.05 ending at x = 52 would overlap it.
    env = make_env([[50, 50], [20, 20]], obstacles=[[53, 40, 60, 60]])
    r = env.step(act([2.0, 0.0], [0.0, 0.0]))
    np.testing.assert_allclose(r.obs.positions[0, 0], [50, 50])
    assert r.info["collided"][0].tolist() == [True, False]
    assert r.info["obstacle_collisions"][0] == 1
    # Ending exactly one radius from the face is legal (open overlap).
    env = make_env([[50, 50], [20, 20]], obstacles=[[53.05, 40, 60, 60]])
    r = env.step(act([1.0, 0.0], [0.0, 0.0]))
    assert r.obs.positions[0, 0, 0] == pytest.approx(51.0)
    env = make_env([[50, 50], [20, 20]], obstacles=[[53.05, 40, 60, 60]])
    r = env.step(act([2.0, 0.0], [0.0, 0.0]))
    assert r.obs.positions[0, 0, 0] == pytest.approx(50.0)  # 52 + 1.05 > 53.05: cancelled


def test_corner_of_rock_uses_disc_distance():
    # Diagonal approach to a corner at (60, 60): ending at (59, 59) is sqrt(2) < 1.05? no: 1.414 > 1.05, legal.
    env = make_env([[57, 57], [20, 20]], obstacles=[[60, 60, 70, 70]])
    r = env.step(act([2.0, 2.0], [0.0, 0.0]))
    np.testing.assert_allclose(r.obs.positions[0, 0], [59, 59])
    r = env.step(act([0.5, 0.5], [0.0, 0.0]))  # (59.5, 59.5) is 0.707 from the corner: cancelled
    np.testing.assert_allclose(r.obs.positions[0, 0], [59, 59])
    assert r.info["collided"][0, 0]


def test_map_edge_cancels():
    env = make_env([[1.5, 50], [98.5, 98.5]])
    r = env.step(act([-1.0, 0.0], [1.0, 0.0]))
    np.testing.assert_allclose(r.obs.positions[0], [[1.5, 50], [98.5, 98.5]])
    assert r.info["collided"][0].all()
    r = env.step(act([-0.45, 0.0], [0.0, 0.45]))  # ending at 1.05 from the edge is legal
    np.testing.assert_allclose(r.obs.positions[0], [[1.05, 50], [98.5, 98.95]])
    assert not r.info["collided"].any()


def test_rovers_pass_through_each_other_but_collide():
    env = make_env([[50, 50], [53, 50], [80, 80]])
    r = env.step(act([1.0, 0.0], [0.0, 0.0], [0.0, 0.0]))  # centres 2.0 apart <= 2.1
    assert r.info["collided"][0].tolist() == [True, True, False]
    assert r.info["agent_collisions"][0] == 1
    r = env.step(act([2.0, 0.0], [0.0, 0.0], [0.0, 0.0]))  # moves onto rover 1: not blocked
    np.testing.assert_allclose(r.obs.positions[0, 0], [53, 50])
    assert r.info["agent_collisions"][0] == 1


def test_collision_pairs_counted_once_each():
    env = make_env([[50, 50], [51, 50], [52, 50], [90, 90]])
    r = env.step(np.zeros((1, 4, 2)))
    assert r.info["agent_collisions"][0] == 3  # (0,1), (0,2), (1,2)
    assert r.info["collided"][0].tolist() == [True, True, True, False]


def test_target_credit_goes_to_nearest_then_lowest_index():
    env = make_env([[50, 50], [52, 50], [80, 80]], targets=[[51.2, 50], [51, 50], [80.5, 80]])
    # After zero moves: target 0 is 1.2 from rover 0 and 0.8 from rover 1 -> rover 1.
    # Target 1 is 1.0 from both: not strictly closer than 1.0 -> not collected.
    # Target 2 is 0.5 from rover 2.
    r = env.step(np.zeros((1, 3, 2)))
    assert r.info["found"][0].tolist() == [0, 1, 1]
    assert env.targets_alive[0, :3].tolist() == [False, True, False]
    r = env.step(act([0.1, 0.0], [-0.1, 0.0], [0.0, 0.0]))  # now both 0.9 from target 1: tie -> rover 0
    assert r.info["found"][0].tolist() == [1, 0, 0]


def test_collected_target_disappears_from_lidar_and_grid():
    env = make_env([[50, 50], [90, 90]], targets=[[50.5, 50], [50, 58], [5, 95]])
    assert env.observe().grid[0, 1, 56:60, 48:52].any()
    before = env.observe()
    assert before.lidar[0, 0, 36 + 9] < 1.0
    env.step(np.zeros((1, 2, 2)))
    r = env.step(act([0.0, 2.0], [0.0, 0.0]))
    r = env.step(act([0.0, 2.0], [0.0, 0.0]))
    r = env.step(act([0.0, 2.0], [0.0, 0.0]))
    r = env.step(act([0.0, 1.5], [0.0, 0.0]))  # at y = 57.5: within 0.5 of target 1
    assert env.targets_alive[0, :3].tolist() == [False, False, True]
    assert np.all(r.obs.lidar[0, :, 36:72] == 1.0)
    assert r.obs.grid[0, 1, 40:70, 40:70].sum() == 0 and r.obs.grid[0, 1, 93:97, 3:7].any()


@pytest.mark.parametrize("reward_type,expected", [
    ("local", [2 - 1 / 7, 1.0, -1 / 7]),
    ("mixed", [2 - 1 / 7 + 0.2 * 3, 1.0 + 0.2 * 3, -1 / 7 + 0.2 * 3]),
    ("global", [3 - 1 / 7, 3.0, 3 - 1 / 7]),
])
def test_rewards_eq7(reward_type, expected):
    found = np.array([[2, 1, 0]])
    collided = np.array([[True, False, True]])
    got = rewards(found, collided, reward_type, 1 / 7, 0.2)
    np.testing.assert_allclose(got[0], expected, rtol=1e-6)


def test_reward_type_and_weights_flow_through_the_env():
    env = make_env([[50, 50], [51, 50]], targets=[[50.5, 50.5]], reward_type="global", collision_weight=0.5)
    r = env.step(np.zeros((1, 2, 2)))
    # Target credited to rover 0 (0.707 vs 0.707 -> tie -> lowest index); both collide (1.0 apart).
    np.testing.assert_allclose(r.rewards[0], [1 - 0.5, 1 - 0.5])


def test_terminates_when_all_reachable_targets_are_gone():
    # Target 1 sits inside a rock: unreachable, so collecting target 0 ends the episode.
    env = make_env([[50, 50], [90, 90]], targets=[[50.5, 50], [72, 72]], obstacles=[[70, 70, 75, 75]])
    assert env.targets_reachable[0, :2].tolist() == [True, False]
    r = env.step(np.zeros((1, 2, 2)))
    assert r.terminated[0] and not r.truncated[0]
    ep = r.info["episode"]
    assert ep["done"][0] and ep["targets_explored"][0] == 1 and ep["reachable_targets"][0] == 1
    assert ep["length"][0] == 1


def test_truncates_at_step_limit_and_autoresets():
    env = make_env([[50, 50], [90, 90]], targets=[[10, 10]], max_steps=3)
    for _ in range(3):
        r = env.step(act([0.5, 0.0], [0.0, 0.0]))
    assert r.truncated[0] and not r.terminated[0]
    assert r.info["final_obs"].positions[0, 0, 0] == pytest.approx(51.5)
    assert r.info["episode"]["length"][0] == 3
    # The returned observation belongs to the next episode (generated layout, step count 0).
    assert env.step_count[0] == 0
    assert not np.allclose(r.obs.positions[0], r.info["final_obs"].positions[0])


def test_episode_metrics_accumulate():
    env = make_env([[50, 50], [51, 50]], targets=[[30, 30]], obstacles=[[52.5, 40, 60, 60]], max_steps=4)
    for _ in range(4):
        r = env.step(act([0.0, 0.0], [1.0, 0.0]))  # rover 1 bumps the rock every step
    ep = r.info["episode"]
    assert ep["agent_collisions"][0] == 4  # the pair touches every step
    assert ep["obstacle_collisions"][0] == 4
    assert ep["return"][0] == pytest.approx(-8 / 7, rel=1e-5)


def test_bad_actions_raise():
    env = make_env([[50, 50], [90, 90]])
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((1, 3, 2)))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([[[np.nan, 0], [0, 0]]]))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([[[np.inf, 0], [0, 0]]]))


def test_same_seed_same_rollout_and_batch_is_exact():
    cfg = small_env_config(num_agents=7)
    cfg.num_envs = 4
    cfg.layout.mode = "rich"

    def rollout(seed):
        env = KinematicSwarmEnv(cfg)
        obs = env.reset(seed)
        rng = np.random.default_rng(seed)
        out = [obs.lidar.copy()]
        for _ in range(30):
            r = env.step(rng.uniform(-2, 2, (4, 7, 2)))
            out += [r.obs.lidar.copy(), r.rewards.copy(), r.obs.grid.copy()]
        return out

    a, b, c = rollout(5), rollout(5), rollout(6)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))
