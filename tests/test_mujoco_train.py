"""The unchanged learner trains on the MuJoCo backend, and a policy crosses backends."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from helpers import TINY_RUN, TINY_WORLD

from mjswarm.config import load_config
from mjswarm.envs import make_env
from mjswarm.learn.evaluate import evaluate
from mjswarm.learn.policy import load_policy
from mjswarm.learn.trainer import train

ROOT = Path(__file__).resolve().parents[1]
TINY = [*TINY_RUN, "train.total_samples=120", "train.progress=false", "train.tensorboard=false",
        "train.final_eval_episodes=0"]


def test_training_runs_an_iteration_on_mujoco_and_the_policy_crosses_backends(tmp_path):
    cfg = load_config(ROOT / "configs/mujoco/slide.yaml", TINY)
    assert cfg.env.backend == "mujoco" and cfg.env.occupancy == "rendered"
    out = train(cfg, tmp_path / "run")
    assert out["iteration"] >= 1 and out["samples"] >= 120
    rows = (tmp_path / "run" / "metrics.csv").read_text().strip().splitlines()
    assert len(rows) >= 2  # header + one iteration
    # The MuJoCo-trained policy runs on both backends (and so would a kinematic-trained one:
    # the observation encoding is shared).
    policy = load_policy(tmp_path / "run")
    for backend in ("kinematic", "mujoco"):
        env_cfg = load_config(None, TINY_WORLD + [f"env.backend={backend}"]).env
        result = evaluate(policy, env_cfg, episodes=1, seed=3, trajectories=False)
        assert len(result.records) == 1 and 1 <= result.records[0]["length"] <= env_cfg.max_steps


def test_same_actions_drive_both_backends_alike():
    """A policy's actions mean the same on both backends: free-space moves land within 0.2 m."""
    over = TINY_WORLD + ["env.layout.mode=fixed", "env.num_envs=1"]
    kin = make_env(load_config(None, over + ["env.backend=kinematic"]).env)
    mj = make_env(load_config(None, over + ["env.backend=mujoco", "env.occupancy=raster"]).env)
    try:
        a, b = kin.reset(seed=1), mj.reset(seed=1)
        np.testing.assert_allclose(a.positions, b.positions, atol=1e-6)
        step = np.array([[[0.5, 0.3], [-0.4, 0.2], [0.1, -0.6]]])
        for _ in range(3):
            ra, rb = kin.step(step), mj.step(step)
        assert np.abs(ra.obs.positions - rb.obs.positions).max() < 0.2
    finally:
        kin.close()
        mj.close()
