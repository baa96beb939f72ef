"""EGL rendering of recorded episodes: real pixels, both backends, markers that vanish."""

from __future__ import annotations

import numpy as np
import pytest

from mjswarm.envs import make_env
from mjswarm.layout import LayoutConfig
from mjswarm.policies import RandomPolicy, ZeroPolicy
from mjswarm.record.episode import run_episode
from tests.helpers import make_layout, small_env_config


def _record(policy, steps: int = 6, backend: str = "kinematic", num_agents: int = 3):
    cfg = small_env_config(num_agents=num_agents, max_steps=steps, backend=backend, occupancy_grid=False,
                           layout=LayoutConfig(num_targets=30, num_obstacles=5))
    env = make_env(cfg, autoreset=False)
    try:
        return run_episode(env, lambda obs: policy.act(obs), seed=3)
    finally:
        env.close()


def _green(frame: np.ndarray) -> int:
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    return int(((g > 150) & (r < 120) & (b < 120)).sum())


def test_egl_renders_moving_rovers():
    from mjswarm.record.render import EpisodeRenderer

    record = _record(RandomPolicy(2.0, seed=1))
    assert record.positions.shape == (7, 3, 2) and record.steps == 6
    with EpisodeRenderer(size=128, camera="top", trail=5, beams_of=0) as renderer:
        first, last = renderer.frame(record, 0), renderer.frame(record, record.steps)
    assert first.shape == (128, 128, 3) and first.dtype == np.uint8
    assert first.std() > 10, "a real image, not a blank buffer"
    assert np.abs(first.astype(int) - last.astype(int)).sum(axis=2).astype(bool).sum() > 50


@pytest.mark.parametrize("camera", ["follow", "orbit"])
def test_other_cameras(camera):
    from mjswarm.record.render import EpisodeRenderer

    record = _record(RandomPolicy(2.0, seed=2), steps=2)
    with EpisodeRenderer(size=96, camera=camera, beams_of=None) as renderer:
        frames = list(renderer.frames(record))
    assert len(frames) == 3 and all(f.shape == (96, 96, 3) and f.std() > 5 for f in frames)


def test_collected_markers_disappear():
    from mjswarm.record.render import EpisodeRenderer

    cfg = small_env_config(num_agents=1, max_steps=2, occupancy_grid=False)
    env = make_env(cfg, autoreset=False)
    env.reset(0)
    layout = make_layout([[50.0, 50.0]], targets=[[50.5, 50.0], [80.0, 80.0]])
    env.reset = lambda seed=None: (env.set_layout(0, layout), env.observe())[1]  # replay this layout
    record = run_episode(env, ZeroPolicy().act, seed=0)
    assert record.alive[0].tolist() == [True, True] and record.alive[1].tolist() == [False, True]
    with EpisodeRenderer(size=200, camera="top", trail=0, beams_of=None) as renderer:
        before, after = _green(renderer.frame(record, 0)), _green(renderer.frame(record, 1))
    assert after > 0, "the other marker is still drawn"
    assert before > after * 1.5, "the collected marker is no longer drawn"


def test_mujoco_backend_replays_alike():
    pytest.importorskip("mjswarm.envs.mujoco")
    from mjswarm.record.render import EpisodeRenderer

    record = _record(RandomPolicy(2.0, seed=1), steps=3, backend="mujoco")
    assert record.params["backend"] == "mujoco"
    with EpisodeRenderer(size=96) as renderer:
        frames = list(renderer.frames(record))
        replay = renderer.replay
        np.testing.assert_allclose(replay.index.rovers.positions(replay.data), record.positions[-1], atol=1e-9)
    assert len(frames) == 4 and frames[-1].std() > 10


def test_kinematic_episode_is_replayed_in_the_backend_scene():
    """One scene for both backends: the replay's model is ``build_scene``'s (rover entities, named walls)."""
    from mjswarm.record.render import EpisodeRenderer

    record = _record(RandomPolicy(2.0, seed=1), steps=2)
    with EpisodeRenderer(size=64, beams_of=None) as renderer:
        renderer.frame(record, 2)
        model, data = renderer.replay.model, renderer.replay.data
        assert model.geom("wall_east").id >= 0 and model.geom("rover2/shell").id >= 0
        assert model.ngeom > len(record.layout.targets) + len(record.layout.obstacles) + 4
        np.testing.assert_allclose(renderer.replay.index.rovers.positions(data), record.positions[2], atol=1e-9)
