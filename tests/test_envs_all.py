"""Every backend and setting through one interface: shapes, dtypes, ranges, no NaNs.

The registry test: each entry of ``BACKENDS`` must appear in ``VARIANTS``.
"""

from __future__ import annotations

import numpy as np
import pytest

from mjswarm.config import load_config
from mjswarm.envs import BACKENDS, make_env

VARIANTS = {
    "kinematic-fixed": ["env.backend=kinematic"],
    "kinematic-rich-occluded": ["env.backend=kinematic", "env.layout.mode=rich", "env.lidar_occlusion=true",
                                "env.lidar_noise=0.05", "env.reward_type=mixed"],
    "kinematic-rich-features": ["env.backend=kinematic", "env.layout.mode=rich", "env.features.position=true",
                                "env.features.last_action=true", "env.features.time=true",
                                "env.features.coverage=true"],
    "mujoco-slide-raster": ["env.backend=mujoco", "env.mujoco.rover=slide", "env.occupancy=raster"],
    "mujoco-slide-features": ["env.backend=mujoco", "env.mujoco.rover=slide", "env.occupancy=raster",
                              "env.features.position=true", "env.features.coverage=true"],
    "mujoco-slide-rendered": ["env.backend=mujoco", "env.mujoco.rover=slide", "env.occupancy=rendered",
                              "env.layout.mode=rich"],
    "mujoco-diffdrive": ["env.backend=mujoco", "env.mujoco.rover=diffdrive", "env.occupancy=raster"],
    "mujoco-diffdrive-terrain": ["env.backend=mujoco", "env.mujoco.rover=diffdrive", "env.mujoco.world=terrain",
                                 "env.occupancy=raster"],
    "warp-slide": ["env.backend=warp", "env.mujoco.rover=slide"],
    "warp-diffdrive": ["env.backend=warp", "env.mujoco.rover=diffdrive", "env.occupancy=raster"],
    "warp-diffdrive-terrain": ["env.backend=warp", "env.mujoco.rover=diffdrive", "env.mujoco.world=terrain",
                               "env.occupancy=raster"],
}
SLOW = {"warp-slide", "warp-diffdrive", "warp-diffdrive-terrain"}
"""Variants that compile kernels on first use (MuJoCo Warp: ~1-2 min on a CPU, then cached)."""


def test_every_backend_is_covered():
    covered = {o.split("=")[1] for v in VARIANTS.values() for o in v if o.startswith("env.backend=")}
    assert covered == set(BACKENDS)


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n
                                  for n in sorted(VARIANTS)])
def test_reset_step_shapes_and_values(name):
    cfg = load_config(None, VARIANTS[name] + ["env.num_envs=2", "env.num_agents=4", "env.max_steps=4",
                                              "env.layout.num_targets=30", "env.layout.num_obstacles=6",
                                              "env.layout.num_center_obstacles=2"])
    env = make_env(cfg.env)
    try:
        obs = env.reset(seed=1)
        rng = np.random.default_rng(0)
        ended = 0
        for _ in range(5):  # crosses one episode boundary (max_steps 4): auto-reset included
            r = env.step(rng.uniform(-2, 2, (2, 4, 2)))
            o = r.obs
            assert o.lidar.shape == (2, 4, 108) and o.lidar.dtype == np.float32
            assert np.isfinite(o.lidar).all() and (o.lidar >= 0).all() and (o.lidar <= 1).all()
            assert o.positions.shape == (2, 4, 2) and np.isfinite(o.positions).all()
            f = cfg.env.features.dim
            assert o.policy_input().shape == (2, 4, 108 + f) and o.policy_input().dtype == np.float32
            if f:
                assert np.isfinite(o.features).all() and (np.abs(o.features) <= 1).all()
            else:
                assert o.features is None
            assert o.grid.shape == (2, 3, 100, 100) and o.grid.dtype == np.uint8 and o.grid.max() <= 1
            assert o.grid[:, 0].any(axis=(1, 2)).all() and o.grid[:, 2].any(axis=(1, 2)).all()
            assert r.rewards.shape == (2, 4) and np.isfinite(r.rewards).all()
            assert r.terminated.shape == r.truncated.shape == (2,)
            for key in ("found", "collided"):
                assert r.info[key].shape == (2, 4)
            if r.info["episode"] is not None:
                ended += int(r.info["episode"]["done"].sum())
                assert np.isfinite(r.info["final_obs"].lidar).all()
        assert obs.lidar.shape == (2, 4, 108)
        assert ended == 2  # both environments truncated at step 4
    finally:
        env.close()
