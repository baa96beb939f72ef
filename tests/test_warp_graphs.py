"""Chunks of physics steps recorded as Warp graphs (``env.mujoco.graph_capture``) replay what launching their
kernels one by one does, on Warp's CPU device."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco_warp")

from mjswarm.config import load_config  # noqa: E402
from mjswarm.envs import make_env  # noqa: E402
from mjswarm.envs.warp_env import _warp  # noqa: E402
from mjswarm.envs.warp_graphs import RecordedChunks  # noqa: E402


def test_a_chunk_runs_launched_then_recorded_then_replayed() -> None:
    wp, _ = _warp()

    @wp.kernel
    def double_and_add(x: wp.array(dtype=float), y: wp.array(dtype=float)):
        i = wp.tid()
        x[i] = 2.0 * x[i] + y[i]

    x, y = wp.zeros(3, dtype=float), wp.array([1.0, 2.0, 3.0], dtype=float)

    def steps(k: int) -> None:
        for _ in range(k):
            wp.launch(double_and_add, dim=3, inputs=[x, y])

    chunks = RecordedChunks(wp, steps, x.device)
    expected = np.zeros(3)
    for k, recorded in ((2, []), (2, [2]), (2, [2]), (1, [2]), (1, [1, 2])):
        chunks.run(k)
        for _ in range(k):
            expected = 2 * expected + [1.0, 2.0, 3.0]
        np.testing.assert_array_equal(x.numpy(), expected)  # recording runs the chunk too, once
        assert chunks.recorded == recorded
    y.assign(wp.array([0.0, 0.0, 1.0], dtype=float))  # written in place: a replay reads the new values
    chunks.run(2)
    np.testing.assert_array_equal(x.numpy(), 4 * expected + [0.0, 0.0, 3.0])
    eager = RecordedChunks(wp, steps, x.device, enabled=False)
    for _ in range(3):
        eager.run(2)
    assert eager.recorded == []


@pytest.mark.slow
@pytest.mark.parametrize("config", ["slide", "diffdrive", "terrain"])
def test_recorded_physics_steps_are_bit_identical_to_launched_ones(config: str) -> None:
    """Rover poses, LIDAR, contact flags and rewards over guidance steps in which rovers hit rocks and each other:
    the same bits with and without graph capture (the diffdrive controller runs between recorded control periods,
    terrain has a heightfield per world)."""
    runs = {}
    for capture in ("false", "true"):
        sets = ["env.num_envs=3", "env.backend=warp", "env.occupancy=raster", f"env.mujoco.graph_capture={capture}"]
        env = make_env(load_config(f"configs/mujoco/{config}.yaml", sets).env)
        env.reset(3)
        rng = np.random.default_rng(0)
        steps = []
        for _ in range(4):
            result = env.step(rng.uniform(-2, 2, (3, env.num_agents, 2)))
            steps.append([env.positions.copy(), result.obs.lidar, result.rewards, result.info["collided"],
                          result.info["agent_collisions"]])
        runs[capture] = steps
        assert bool(env._chunks.recorded) == (capture == "true")
        env.close()
    for step, (launched, replayed) in enumerate(zip(runs["false"], runs["true"], strict=True)):
        for name, a, b in zip(("positions", "lidar", "rewards", "collided", "agent_collisions"), launched, replayed,
                              strict=True):
            np.testing.assert_array_equal(b, a, err_msg=f"step {step}: {name}")
    assert sum(int(s[3].sum()) for s in runs["true"]) > 0  # the contact fold had contacts to record
