"""Bad input fails before any work, naming the field and what is allowed."""

from __future__ import annotations

import pytest

from mjswarm.config import ConfigError, load_config
from mjswarm.typedconfig import parse_overrides


def test_defaults_are_the_thesis_table():
    env = load_config(None).env
    assert (env.num_agents, env.layout.num_targets, env.layout.num_obstacles) == (7, 140, 15)
    assert (env.max_action, env.collision_radius, env.target_radius) == (2.0, 2.1, 1.0)
    assert (env.lidar_beams, env.lidar_range, env.max_steps) == (36, 20.0, 100)
    assert env.layout.map_size == (100.0, 100.0) and env.layout.obstacle_size == (5.0, 5.0)
    assert env.layout.spawn_radius == 10.0 and env.collision_weight == pytest.approx(1 / 7)


def test_overrides_parse_yaml_values():
    assert parse_overrides(["env.layout.map_size=[50, 60]", "a=true", "b=x"]) == {
        "env": {"layout": {"map_size": [50, 60]}}, "a": True, "b": "x"}
    cfg = load_config(None, ["env.num_agents=3", "env.reward_type=global", "env.layout.map_size=[50,60]"])
    assert cfg.env.num_agents == 3 and cfg.env.reward_type == "global" and cfg.env.layout.map_size == (50.0, 60.0)


def test_yaml_base_inheritance(tmp_path):
    (tmp_path / "base.yaml").write_text("env:\n  num_agents: 3\n  max_steps: 50\n")
    (tmp_path / "child.yaml").write_text("base: base.yaml\nenv:\n  max_steps: 70\n")
    cfg = load_config(tmp_path / "child.yaml")
    assert cfg.env.num_agents == 3 and cfg.env.max_steps == 70


@pytest.mark.parametrize("override,message", [
    ("env.num_agnets=3", "unknown config key 'env.num_agnets'; did you mean 'env.num_agents'"),
    ("env.layout.num_target=3", "did you mean 'env.layout.num_targets'"),
    ("envv.num_agents=3", "did you mean 'env'"),
    ("env.num_agents=-2", r"env.num_agents: must be >= 1, got -2"),
    ("env.layout.num_targets=-1", r"env.layout.num_targets: must be >= 0"),
    ("env.num_agents=40", r"env.num_agents: 40 rovers do not fit a spawn ring .* allowed: 1..29"),
    ("env.layout.obstacle_size=[120,5]", r"env.layout.obstacle_size: must lie in \(0, map_size\)"),
    ("env.reward_type=team", r"env.reward_type: 'team' is not one of \['local', 'mixed', 'global'\]"),
    ("env.num_agents=seven", r"env.num_agents: expected an integer, got 'seven'"),
    ("env.lidar_occlusion=3", r"env.lidar_occlusion: expected true or false"),
    ("env.layout.map_size=[10]", r"env.layout.map_size: expected 2 values"),
    ("env.occupancy=rendered", r"env.occupancy: 'rendered' needs env.backend=mujoco"),
    ("env.layout.spawn_radius=80", r"env.layout.spawn_radius: must lie in \(0, 50.0\)"),
    ("env.layout.mode=chaotic", r"env.layout.mode: 'chaotic' is not one of \['fixed', 'rich'\]"),
    ("env.layout.file=/nonexistent.json", r"env.layout.file: '/nonexistent.json' does not exist"),
])
def test_bad_values_name_the_field(override, message):
    with pytest.raises(ConfigError, match=message):
        load_config(None, [override])


def test_missing_file_and_bad_override_syntax(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(ConfigError, match="key.path=value"):
        load_config(None, ["env.num_agents"])
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        load_config(tmp_path / "list.yaml")


def test_occupancy_auto_renders_on_mujoco_only():
    assert load_config(None).env.occupancy_mode == "raster"
    assert load_config(None, ["env.backend=mujoco"]).env.occupancy_mode == "rendered"
    assert load_config(None, ["env.backend=mujoco", "env.occupancy=raster"]).env.occupancy_mode == "raster"
