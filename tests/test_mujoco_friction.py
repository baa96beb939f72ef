"""Ground friction is a real fidelity knob: slippery ground makes the wheeled rover fall short."""

from __future__ import annotations

import numpy as np

from mjswarm.config import load_config
from mjswarm.envs import make_env
from tests.helpers import make_layout


def distance_driven(friction: float) -> float:
    cfg = load_config(None, ["env.backend=mujoco", "env.mujoco.rover=diffdrive", "env.num_envs=1",
                             "env.num_agents=1", "env.occupancy=raster", "env.mujoco.guidance_period=1.5",
                             f"env.mujoco.ground_friction={friction}"])
    env = make_env(cfg.env, autoreset=False)
    try:
        env.set_layout(0, make_layout([[50, 50]], [[5, 95]]))
        for _ in range(3):
            result = env.step(np.array([[[2.0, 0.0]]]))
        return float(result.obs.positions[0, 0, 0] - 50.0)
    finally:
        env.close()


def test_low_ground_friction_slips():
    grippy, slippery = distance_driven(1.0), distance_driven(0.05)
    assert grippy > 5.0  # three 2 m setpoints: most of 6 m
    assert slippery < grippy - 0.5
