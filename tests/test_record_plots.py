"""Figures: time-step strips, evaluation boxes, the LIDAR scene (moved here from scene_figure.py)."""

from __future__ import annotations

import json

import pytest
from matplotlib.image import imread

from mjswarm.envs import make_env
from mjswarm.layout import LayoutConfig
from mjswarm.policies import RandomPolicy
from mjswarm.record.episode import run_episode
from mjswarm.record.plots import plot_eval_boxes, plot_time_strip, strip_steps
from tests.helpers import small_env_config


def _png_ok(path, min_width: int) -> None:
    img = imread(path)
    assert img.shape[1] >= min_width and img.std() > 0.05


def test_time_strip(tmp_path):
    cfg = small_env_config(num_agents=3, max_steps=12, occupancy_grid=False,
                           layout=LayoutConfig(num_targets=60, num_obstacles=6))
    record = run_episode(make_env(cfg, autoreset=False), RandomPolicy(2.0, seed=0).act, seed=0)
    assert strip_steps(12, 5) == [0, 3, 6, 9, 12]
    out = plot_time_strip(record, tmp_path / "figs" / "strip.png", panels=5)
    _png_ok(out, 5 * 200)
    with pytest.raises(ValueError, match="strip steps"):
        plot_time_strip(record, tmp_path / "bad.png", steps=[0, 99])


def test_eval_boxes(tmp_path):
    out = plot_eval_boxes({"3": [40, 45, 41], "7": [90, 95, 99], "11": [110, 120, 115]}, tmp_path / "box.png",
                          ylabel="targets explored", xlabel="rovers")
    _png_ok(out, 300)


def test_inspect_png_uses_plots(tmp_path):
    from mjswarm.cli import inspect

    js, png = tmp_path / "r.json", tmp_path / "r.png"
    import sys

    argv, sys.argv = sys.argv, ["mjswarm-inspect", "--steps", "3", "--json", str(js), "--png", str(png),
                                "--set", "env.num_agents=2"]
    try:
        assert inspect.main() == 0
    finally:
        sys.argv = argv
    assert len(json.loads(js.read_text())["steps"]) == 3
    _png_ok(png, 300)
