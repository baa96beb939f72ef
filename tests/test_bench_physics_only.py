"""scripts/bench_mujoco.py: the physics-only reference replays the physics the environment ran; every key."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco import rollout

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_replayed_guidance_steps_reach_the_next_recorded_start(rover, monkeypatch):
    """Each recorded guidance step (start state, warm start, every physics step's controls), replayed alone with
    mujoco.rollout, ends bit for bit where the same world's next guidance step started."""
    monkeypatch.syspath_prepend(str(ROOT / "scripts"))
    bench = importlib.import_module("bench_mujoco")
    cfg = bench.env_config(rover, "raster", num_envs=2)
    env = bench.make_env(cfg)
    try:
        rng = bench.warm_up(env, cfg, 0)
        records: list = []
        with bench.recording(records):
            bench.timed_run(env, cfg, rng, 3)
    finally:
        env.close()
    assert len(records) == 3 * cfg.num_envs
    substeps = cfg.mujoco.substeps
    assert all(sum(len(c) for c in r.controls) == substeps for r in records)
    roll = rollout.Rollout(nthread=0)
    for now, after in zip(records, records[cfg.num_envs:]):  # the same world one guidance step later
        controls = np.concatenate(now.controls)[None]
        states = np.empty((1, substeps, now.state.size))
        roll.rollout([now.model], [mujoco.MjData(now.model)], initial_state=now.state[None], control=controls,
                     nstep=substeps, initial_warmstart=now.warmstart[None], state=states)
        assert np.array_equal(states[0, -1], after.state)


def test_the_lidar_breakdown_runs(tmp_path, monkeypatch):
    """scripts/bench_lidar.py on 2 worlds: every channel timed and the target cast broken down, into its JSON."""
    import json

    monkeypatch.syspath_prepend(str(ROOT / "scripts"))
    import bench_lidar

    out = tmp_path / "lidar.json"
    assert bench_lidar.main(["--envs", "2", "--repeats", "2", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["targets_geoms"] > data["obstacles_geoms"] > 0 and data["scan_us_per_env_step"] > 0
    parts = data["target_cast_us"]
    assert set(parts) == {"whole", "fixed_one_beam_all_filtered", "bounding_angles_in_range", "beams_after_the_first"}
    assert parts["whole"] > parts["fixed_one_beam_all_filtered"] > 0


@pytest.mark.slow
def test_the_mujoco_benchmark_prints_every_key(monkeypatch, capsys):
    """scripts/bench_mujoco.py on a tiny budget: every speed the docs quote, each ratio read against a ceiling
    timed in turn with it (the threads' own, not the process pool's)."""
    import json

    monkeypatch.syspath_prepend(str(ROOT / "scripts"))
    bench = importlib.import_module("bench_mujoco")
    monkeypatch.setattr(sys, "argv", ["bench_mujoco.py", "--steps", "2", "--envs", "2", "--scaling-steps", "2",
                                      "--repeats", "1", "--pairs", "1"])
    bench.main()
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    keys = ("slide_raster", "diffdrive_raster", "terrain_raster", "diffdrive_terrain_raster")
    assert set(result["physics_fraction"]) == set(keys) and all(result["physics_fraction"][k] > 0 for k in keys)
    for field in ("workers", "workers_diffdrive", "threads"):
        assert set(result[field]) == {"1", "2"} and set(result[f"{field}_independent"]) == {"2"}
    ceiling = result["threads_independent"]["2"] / result["threads"]["1"]
    assert result["threads_ceiling_ratio"] == pytest.approx(ceiling, abs=0.01)
    assert result["threads_efficiency"] == pytest.approx(result["threads_ratio"] / result["threads_ceiling_ratio"],
                                                         abs=0.02)  # one pair: it is the medians
    assert len(result["threads_efficiency_shares"]) == 1


@pytest.mark.slow
def test_the_thread_sections_breakdown_runs():
    """scripts/thread_sections.py splits a step on 1 and 2 physics threads into its sections, the native loops the
    threads share and the caller's rest: every part measured, none negative, both threads in the loops, the
    imbalance of the two on 2; the calls it wrapped are put back."""
    from mjswarm.envs.mujoco import guidance

    step_worlds = guidance.step_worlds
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        sections = importlib.import_module("thread_sections")
        result = sections.measure(envs=2, steps=3, threads=2)
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    assert guidance.step_worlds is step_worlds
    assert result["total_s"] > 0 and result["team_s"] > 0 and result["native_thread_s"] > 0
    assert result["serial_s"] >= 0 and result["caller_s"] > 0 and result["serial_native_s"] >= 0
    assert result["imbalance"] >= 0
