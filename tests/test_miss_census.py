"""scripts/miss_census.py: every target of every episode is counted exactly once, and the files are written."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

from mjswarm.layout import Layout
from mjswarm.record.episode import EpisodeRecord

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "miss_census.py"


def load_script():
    spec = importlib.util.spec_from_file_location("miss_census", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_left_target_falls_in_the_band_of_its_closest_approach():
    census = load_script().census
    layout = Layout((100.0, 100.0), np.array([[10.0, 10.0]]), np.array([[11.5, 10.0], [10.0, 14.0], [90.0, 90.0],
                                                                         [40.0, 40.0]]), np.zeros((0, 4)))
    positions = np.array([[[10.0, 10.0]], [[12.0, 10.0]], [[13.0, 10.0]]])  # passes 0.5 m from target 0
    alive = np.array([[True, True, True, True], [True, True, True, True], [True, True, True, False]])
    record = EpisodeRecord(layout=layout, positions=positions, alive=alive, lidar=np.zeros((3, 1, 3)),
                           rewards=np.zeros((2, 1)), found=np.zeros((2, 1)), collided=np.zeros((2, 1), bool),
                           agent_collisions=np.zeros(2), obstacle_collisions=np.zeros(2))
    row = census(record, rover_radius=1.0, target_radius=1.0)
    assert row["collected"] == 1 and row["unreachable"] == 0
    assert row["passed within 0-2 m"] == 1 and row["passed within 2-5 m"] == 1 and row["passed beyond 20 m"] == 1


def test_the_script_counts_every_target_once(tmp_path):
    assert load_script().main(["--out", str(tmp_path), "--policies", "planner", "random", "--episodes", "2",
                               "--config", "configs/quick.yaml"]) == 0
    summary = json.loads((tmp_path / "miss_census.json").read_text())
    for row in summary["policies"].values():
        parts = sum(v for k, v in row.items() if k != "targets")
        assert parts == row["targets"] > 0
    assert summary["policies"]["planner"]["collected"] > summary["policies"]["random"]["collected"]
    assert "| planner |" in (tmp_path / "miss_census.md").read_text()
