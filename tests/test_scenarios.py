"""Scenarios (mjswarm/scenarios): the registry, every scenario on every backend, coverage against a brute
force, and a coverage run through training, evaluation and an ablation report.

The registry test: each entry of ``SCENARIOS`` must appear in ``PRIMARY_RANGE`` (the parametrised
tests run every scenario there on every backend) and have its section in ``ScenarioSections``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import typing
from pathlib import Path

import numpy as np
import pytest
import yaml
from helpers import TINY_RUN, make_layout, small_env_config

from mjswarm.config import load_config
from mjswarm.envs import BACKENDS, make_env
from mjswarm.envs.core import episode_keys
from mjswarm.envs.kinematic import KinematicSwarmEnv
from mjswarm.layout import LayoutConfig
from mjswarm.scenarios import SCENARIOS, ScenarioSections, scenario_type

ROOT = Path(__file__).resolve().parents[1]

PRIMARY_RANGE = {
    "exploration": lambda ep: (0.0, ep["reachable_targets"]),
    "coverage": lambda ep: (0.0, 100.0),
}
"""Per scenario: the range its primary metric must lie in, given the episode's statistics."""


def test_every_scenario_is_registered_covered_and_configured():
    assert set(PRIMARY_RANGE) == set(SCENARIOS)
    sections = typing.get_type_hints(ScenarioSections)
    assert set(sections) == set(SCENARIOS)
    for name, cls in SCENARIOS.items():
        assert cls.name == name and sections[name] is cls.Config
        assert cls.primary in cls.metrics and set(cls.context_metrics) <= set(cls.metrics) and cls.short
        for f in dataclasses.fields(cls.Config):  # every section field is set by its dotted path
            value = getattr(cls.Config(), f.name)
            got = load_config(None, [f"env.scenario={name}", f"env.scenarios.{name}.{f.name}={json.dumps(value)}"])
            assert getattr(getattr(got.env.scenarios, name), f.name) == value


@pytest.mark.parametrize("backend", [pytest.param(b, marks=pytest.mark.slow) if b == "warp" else b for b in BACKENDS])
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scenario_on_backend(name, backend):
    cfg = load_config(None, [f"env.scenario={name}", f"env.backend={backend}", "env.occupancy=raster",
                             "env.num_envs=2", "env.num_agents=4", "env.max_steps=4", "env.layout.mode=rich",
                             "env.layout.num_targets=30", "env.layout.num_obstacles=6",
                             "env.layout.num_center_obstacles=2", "env.features.coverage=true"])
    env = make_env(cfg.env)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-2, 2, (8, 2, 4, 2))
    try:
        obs = env.reset(seed=1)
        assert obs.lidar.shape == (2, 4, 108) and obs.grid.shape == (2, 3, 100, 100)
        episodes = []
        for k in range(5):  # crosses one episode boundary (max_steps 4): auto-reset included
            r = env.step(actions[k])
            o = r.obs
            assert o.policy_input().shape == (2, 4, cfg.env.policy_dim) and np.isfinite(o.policy_input()).all()
            assert (o.lidar >= 0).all() and (o.lidar <= 1).all() and o.grid.max() <= 1
            assert r.rewards.shape == (2, 4) and r.rewards.dtype == np.float32 and np.isfinite(r.rewards).all()
            assert r.info["found"].shape == (2, 4) and (r.info["found"] >= 0).all()
            assert r.terminated.shape == r.truncated.shape == (2,)
            if r.info["episode"] is not None:
                ep = r.info["episode"]
                assert set(ep) == {*episode_keys(scenario_type(name)), "done"}
                episodes += [{k: float(v[i]) for k, v in ep.items()} for i in np.flatnonzero(ep["done"])]
        assert len(episodes) == 2
        primary = scenario_type(name).primary
        for ep in episodes:
            assert all(math.isfinite(v) for v in ep.values())
            lo, hi = PRIMARY_RANGE[name](ep)
            assert lo <= ep[primary] <= hi, (primary, ep)
        if name == "coverage":  # no targets: nothing for the target channel or the markers
            assert env.targets.shape[1] == 0 and (o.lidar[..., 36:72] == 1.0).all() and not o.grid[:, 1].any()
        # the scenario's state resumes bit for bit, an auto-reset included
        state = env.state_dict()
        first = [env.step(a) for a in actions[5:8]]
        env.load_state_dict(state)
        again = [env.step(a) for a in actions[5:8]]
        for a, b in zip(first, again, strict=True):
            np.testing.assert_array_equal(a.rewards, b.rewards)
            np.testing.assert_array_equal(a.obs.policy_input(), b.obs.policy_input())
            assert (a.info["episode"] is None) == (b.info["episode"] is None)
            if a.info["episode"] is not None:
                for key, value in a.info["episode"].items():
                    np.testing.assert_array_equal(value, b.info["episode"][key], err_msg=key)
    finally:
        env.close()


# ----------------------------------------------------------------------------- coverage, by brute force
MAP = (20.0, 15.0)
ROCK = [9.0, 2.0, 13.0, 6.0]
STARTS = [[5.0, 10.0], [9.0, 10.0]]  # 4 m apart: their 3 m footprints overlap
MOVES = [[[0.0, 2.0], [0.0, 2.0]], [[-1.5, 0.0], [0.5, 1.5]], [[-1.5, -2.0], [1.5, -1.5]], [[0.0, -2.0], [2.0, -2.0]]]
"""Abreast first (new cells between them lie in both footprints), then apart; rover 0 ends 2 m from the west edge."""


def coverage_env(**section) -> KinematicSwarmEnv:
    layout = LayoutConfig(map_size=MAP, num_targets=3, num_obstacles=1, num_center_obstacles=0,
                          obstacle_size=(2.0, 2.0), spawn_radius=3.0)
    cfg = small_env_config(num_agents=2, layout=layout, scenario="coverage", reward_type="local")
    cfg.scenarios.coverage = dataclasses.replace(cfg.scenarios.coverage, **section)
    env = KinematicSwarmEnv(cfg)
    env.set_layout(0, make_layout(STARTS, targets=[[1.0, 1.0]], obstacles=[ROCK], map_size=MAP))
    return env


def brute_cells(cell: float) -> list[tuple[float, float, bool]]:
    """(centre x, centre y, free) of every raster cell: ceil(side / cell) cells per axis, free when no rock
    overlaps the cell's open interior."""
    gx, gy = math.ceil(MAP[0] / cell), math.ceil(MAP[1] / cell)
    cx, cy = MAP[0] / gx, MAP[1] / gy
    out = []
    for row in range(gy):
        for col in range(gx):
            x0, y0 = col * cx, row * cy
            rock = x0 + cx > ROCK[0] and x0 < ROCK[2] and y0 + cy > ROCK[1] and y0 < ROCK[3]
            out.append((x0 + cx / 2, y0 + cy / 2, not rock))
    return out


def test_coverage_matches_a_brute_force_count():
    radius, cell = 3.0, 1.3  # 1.3 m does not divide the map: 16 x 12 cells of 1.25 m
    env = coverage_env(footprint_radius=radius, cell=cell)
    assert env.targets.shape[1] == 0  # the layout's target was dropped
    cells = brute_cells(cell)
    free = [(x, y) for x, y, ok in cells if ok]
    covered: set[tuple[float, float]] = set()
    shared = 0

    def sweep(positions: np.ndarray) -> list[int]:
        """Cover the free cells within radius, credit each new one to the nearest rover (lowest index on ties)."""
        nonlocal shared
        found = [0] * len(positions)
        for c in free:
            if c in covered:
                continue
            d = [math.dist(c, p) for p in positions]
            if min(d) < radius:
                covered.add(c)
                found[min(range(len(d)), key=lambda i: (d[i], i))] += 1
                shared += sum(x < radius for x in d) > 1
        return found

    sweep(np.array(STARTS))
    start, shared = 100.0 * len(covered) / len(free), 0
    for k, move in enumerate(MOVES):
        r = env.step(np.array([move]))
        assert not r.info["collided"].any()
        expect = sweep(env.positions[0])
        assert r.info["found"][0].tolist() == expect, k
        # local reward: the percentage points of free area the rover newly covered
        np.testing.assert_allclose(r.rewards[0], np.array(expect) * 100.0 / len(free), rtol=1e-6)
        stats = env._stats
        assert stats["coverage"][0] == pytest.approx(100.0 * len(covered) / len(free))
        area = (MAP[0] / 16) * (MAP[1] / 12)
        assert stats["covered_area"][0] == pytest.approx(len(covered) * area)
        assert stats["free_area"][0] == pytest.approx(len(free) * area)
    np.testing.assert_allclose(env.positions[0], [[2.0, 8.0], [13.0, 10.0]])  # every move went through
    assert 100.0 * len(covered) / len(free) > start
    assert shared > 0  # new cells in both footprints at once: the credit rule was exercised


def test_coverage_terminates_at_its_threshold():
    probe = coverage_env()
    levels = []
    for move in MOVES:
        probe.step(np.array([move]))
        levels.append(float(probe._stats["coverage"][0]))
    assert levels[1] > levels[0]
    env = coverage_env(terminate_at=levels[1])
    first = env.step(np.array([MOVES[0]]))
    second = env.step(np.array([MOVES[1]]))
    assert not first.terminated[0] and second.terminated[0] and not second.truncated[0]
    assert second.info["episode"]["coverage"][0] == pytest.approx(levels[1])


# ----------------------------------------------------------------------------- coverage through the tools
QUIET = [*TINY_RUN, "env.scenario=coverage", "train.torch_threads=1", "train.tensorboard=false",
         "train.progress=false"]


def test_coverage_trains_and_evaluates(tmp_path, monkeypatch, capsys):
    from mjswarm.cli.train import main

    monkeypatch.chdir(ROOT)
    out = tmp_path / "run"
    assert main(["--config", "configs/default.yaml", "--out", str(out), "--set", *QUIET, "train.total_samples=240",
                 "train.final_eval_episodes=2"]) == 0, capsys.readouterr().err
    assert "coverage (% of free area)" in capsys.readouterr().err  # the final evaluation's line
    with open(out / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert "coverage" in rows[0] and "targets_explored" not in rows[0]
    assert all(0.0 <= float(r["coverage"]) <= 100.0 for r in rows if r["coverage"])
    summary = json.loads((out / "eval.json").read_text())["summary"]
    assert set(summary) >= {"coverage", "covered_area", "free_area", "return"} and "targets_explored" not in summary
    for name in ("checkpoints/best.pt", "policy.pt", "learning_curve.png", "trace.png"):
        assert (out / name).is_file(), name


TINY_GRID = {
    "env.num_envs": 2, "env.num_agents": 3, "env.max_steps": 12, "env.layout.map_size": [40.0, 40.0],
    "env.layout.num_obstacles": 3, "env.layout.spawn_radius": 5.0,
    "env.layout.center_obstacle_radius": 10.0, "env.layout.num_center_obstacles": 1, "env.grid_cells": [40, 40],
    "env.occupancy_grid": False, "algo.name": "ippo", "algo.batch_size": 72, "algo.minibatches": 1,
    "train.device": "cpu", "env.scenario": "coverage",
}


def test_coverage_ablation_report(tmp_path):
    """A real coverage grid (cells run in this process): every table and plot reads the scenario's names."""
    from mjswarm.ablate.cells import expand
    from mjswarm.ablate.grid import load_grid
    from mjswarm.ablate.jobs import run_cell
    from mjswarm.ablate.report import write_report

    grid_data = {
        "name": "coverage", "overrides": TINY_GRID, "train_backends": ["kinematic"],
        "eval_backends": ["kinematic", "mujoco"], "seeds": [0],
        "axes": [
            {"name": "arm", "stage": "train", "values": {"ref": {}, "epochs2": {"algo.epochs": 2}}},
            {"name": "knob", "stage": "eval", "backends": ["mujoco"],
             "values": {"default": {}, "latency1": {"env.action_latency": 1}}},
            {"name": "agents", "stage": "eval", "values": {"n3": {}, "n2": {"env.num_agents": 2}}},
        ],
        "budgets": {"train_samples": 144, "eval_episodes": 2, "eval_num_envs": 2},
        "report": {"knob_axis": "knob", "scalability_axis": "agents", "learner_axis": "arm", "learner_threshold": 5},
    }
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid_data, sort_keys=False))
    grid = load_grid(path)
    cells = expand(grid)
    out = tmp_path / "out"
    records = {}
    for cell in cells:  # trainings come first
        parent = records.get(cell.depends, {}).get("result", {}).get("checkpoint")
        records[cell.id] = run_cell(cell.to_dict(), str(out), 1, parent)
        assert records[cell.id]["status"] == "ok", records[cell.id].get("traceback")
    report = write_report(grid, str(path), cells, records, out, "mjswarm-ablate grid.yaml").read_text()
    for section in ("## Transfer matrix", "## Which knobs explain the gap", "## Learner settings", "## Scalability"):
        assert section in report, section
    assert "targets" not in report.lower()
    assert "coverage (% of free area)" in report
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {"coverage", "free_area", "train_coverage"} <= set(rows[0])
    assert all(0.0 <= float(r["coverage"]) <= 100.0 for r in rows if r["kind"] == "eval")
    assert (out / "scalability_coverage.png").stat().st_size > 1000


def test_a_grid_runs_one_scenario(tmp_path):
    from mjswarm.ablate.cells import expand
    from mjswarm.ablate.grid import load_grid
    from mjswarm.typedconfig import ConfigError

    grid = {"name": "mixed", "overrides": {"env.num_agents": 3},
            "axes": [{"name": "task", "stage": "train",
                      "values": {"a": {"env.scenario": "exploration"}, "b": {"env.scenario": "coverage"}}}]}
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid))
    with pytest.raises(ConfigError, match=r"env.scenario: a grid runs one scenario"):
        expand(load_grid(path))


def test_a_state_from_before_scenarios_still_loads():
    """Checkpoints written before the seam kept exploration's target arrays among the env's arrays."""
    cfg = load_config(None, ["env.num_envs=2", "env.num_agents=3", "env.layout.mode=rich"])
    env = make_env(cfg.env)
    env.reset(seed=4)
    env.step(np.zeros((2, 3, 2)))
    state = env.state_dict()
    legacy = {k: v for k, v in state.items() if k not in ("scenario", "scenario_name")}
    legacy["arrays"] = {**state["arrays"], **state["scenario"]}
    alive = env.targets_alive.copy()
    env.reset(seed=5)
    env.load_state_dict(legacy)
    np.testing.assert_array_equal(env.targets_alive, alive)
    coverage = make_env(load_config(None, ["env.num_envs=2", "env.num_agents=3", "env.scenario=coverage"]).env)
    with pytest.raises(ValueError, match="exploration"):
        coverage.load_state_dict(state)  # another scenario's state is refused
