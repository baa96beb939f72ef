"""The rover registry: every entry builds and is driven through its named tuning and controller, and a new
rover is one entry (plus, usually, one asset)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mjswarm.config import ConfigError, load_config
from mjswarm.envs import make_env, rovers
from mjswarm.envs.mujoco.controller import CONTROLLERS
from mjswarm.envs.mujoco.rover import TUNINGS
from mjswarm.resources import rover_asset


@pytest.mark.parametrize("name", sorted(rovers.ROVERS))
def test_every_entry_names_an_asset_a_tuning_and_a_controller(name):
    model = rovers.ROVERS[name]
    assert rover_asset(model.asset).is_file()
    assert model.tuning in TUNINGS and model.controller in CONTROLLERS and model.timestep > 0
    cfg = load_config(None, [f"env.mujoco.rover={name}"]).env
    assert cfg.mujoco.physics_timestep == model.timestep


def test_unknown_rover_is_rejected_with_the_known_ones():
    with pytest.raises(ConfigError, match=r"env.mujoco.rover: 'tank' is not one of \['diffdrive', 'slide'\]"):
        load_config(None, ["env.mujoco.rover=tank"])


def test_a_new_rover_is_one_registry_entry(monkeypatch):
    """A heavier-timestep variant of the slide rover, registered at run time, builds and drives like one."""
    variant = dataclasses.replace(rovers.ROVERS["slide"], timestep=0.005, summary="slide rover at 200 Hz")
    monkeypatch.setitem(rovers.ROVERS, "slide_fine", variant)
    over = ["env.backend=mujoco", "env.occupancy=raster", "env.num_envs=1", "env.num_agents=2",
            "env.layout.num_targets=10", "env.mujoco.rover=slide_fine"]
    cfg = load_config(None, over).env
    assert cfg.mujoco.physics_timestep == 0.005 and cfg.mujoco.substeps == 100
    env = make_env(cfg, autoreset=False)
    try:
        env.reset(0)
        start = env.positions.copy()
        env.step(np.full((1, 2, 2), 0.5))
        # Both rovers moved by about the commanded half metre per axis (no rock in the way at the start).
        assert np.allclose(env.positions - start, 0.5, atol=0.1)
    finally:
        env.close()
