"""Packaged data: rover assets and config presets through importlib.resources, checkout paths unchanged."""

from __future__ import annotations

from pathlib import Path

import pytest

from mjswarm.config import ConfigError, load_config
from mjswarm.resources import data_path, preset_names, resolve_config, rover_asset

ROOT = Path(__file__).resolve().parents[1]


def test_presets_are_the_checkouts_configs():
    names = preset_names()
    assert {"default", "quick", "ippo", "mujoco/slide", "mujoco/diffdrive", "thesis/ippo_mixed_rich"} <= set(names)
    assert (data_path("configs") / "quick.yaml").read_text() == (ROOT / "configs/quick.yaml").read_text()
    assert rover_asset("slide.xml").read_text() == (ROOT / "assets/rovers/slide.xml").read_text()


@pytest.mark.parametrize("name", ["mujoco/slide", "mujoco/slide.yaml", "configs/mujoco/slide.yaml"])
def test_a_preset_name_resolves_from_any_directory(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resolve_config(name) == data_path("configs", "mujoco", "slide.yaml")
    cfg = load_config(name)  # its base: ../default.yaml is found too
    assert cfg.env.backend == "mujoco" and cfg.algo.name == "mappo"


def test_an_existing_file_wins_over_a_preset(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "quick.yaml").write_text("env:\n  num_agents: 4\n")
    assert load_config("quick.yaml").env.num_agents == 4
    assert load_config("quick").env.num_agents == 7  # no file named 'quick': the preset


def test_unknown_config_names_the_presets(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for bad in ("nope", "../configs/quick", str(tmp_path / "nope.yaml")):
        with pytest.raises(ConfigError, match="does not exist.*presets: .*mujoco/slide"):
            load_config(bad)
