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
