"""Small builders shared by tests: configs and hand-made layouts."""

from __future__ import annotations

import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.layout import Layout, LayoutConfig


def small_env_config(**overrides) -> EnvConfig:
    """A 1-env, few-rover config on the default 100 x 100 map; keyword args override fields."""
    layout = overrides.pop("layout", LayoutConfig())
    cfg = EnvConfig(num_envs=1, num_agents=overrides.pop("num_agents", 2), layout=layout)
    for key, value in overrides.items():
        setattr(cfg, key, value)
    return cfg


def make_layout(agents, targets=(), obstacles=(), map_size=(100.0, 100.0)) -> Layout:
    return Layout(map_size, np.array(agents, float), np.array(targets, float).reshape(-1, 2),
                  np.array(obstacles, float).reshape(-1, 4))


TINY_WORLD = [
    "env.num_envs=2", "env.num_agents=3", "env.max_steps=20", "env.layout.map_size=[40,40]", "env.grid_cells=[40,40]",
    "env.layout.num_targets=30", "env.layout.num_obstacles=3", "env.layout.num_center_obstacles=1",
    "env.layout.spawn_radius=5", "env.layout.center_obstacle_radius=10",
]
"""--set overrides for a world small enough to train on in a test: 2 envs x 3 rovers, 40 x 40 m, 20 steps."""

TINY_RUN = [*TINY_WORLD, "algo.batch_size=120", "train.device=cpu"]
"""TINY_WORLD plus a 120-sample batch on the CPU: one iteration per 120 agent-samples."""


def two_axis_grid(name: str, knob_values: dict) -> dict:
    """An ablation grid as a YAML mapping: IPPO trained with local or global reward on both backends
    (2 seeds), each policy evaluated on both, with a ``knob`` axis of ``knob_values`` on mujoco."""
    return {
        "name": name,
        "overrides": {"env.num_envs": 2, "env.num_agents": 3, "algo.name": "ippo", "env.occupancy_grid": False},
        "train_backends": ["kinematic", "mujoco"],
        "eval_backends": ["kinematic", "mujoco"],
        "seeds": [0, 1],
        "axes": [
            {"name": "reward", "stage": "train", "values": {"local": {"env.reward_type": "local"},
                                                            "global": {"env.reward_type": "global"}}},
            {"name": "knob", "stage": "eval", "backends": ["mujoco"], "values": knob_values},
        ],
    }
