"""Scripted policies (mjswarm.policies): random, zero, the LIDAR-only heuristic and the privileged planner,
in real environments and through the tools."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import TINY_WORLD

from mjswarm.cli.eval import main as eval_main
from mjswarm.config import load_config
from mjswarm.envs import make_env
from mjswarm.learn.evaluate import evaluate
from mjswarm.learn.named_policy import load_named_policy
from mjswarm.policies import SCRIPTED, PlannerPolicy, RandomPolicy, make_scripted

ROOT = Path(__file__).resolve().parents[1]
WORLD = [*TINY_WORLD, "env.reward_type=mixed"]
SPARSE = ["env.num_envs=2", "env.num_agents=3", "env.max_steps=30", "env.layout.mode=rich", "env.occupancy=raster"]
"""The thesis map with 3 rovers and 30 steps: too few to collect every target, so plans matter."""


def explored(name: str, backend: str = "kinematic", episodes: int = 4) -> float:
    cfg = load_config(None, [*SPARSE, f"env.backend={backend}"]).env
    result = evaluate(make_scripted(name, cfg, seed=0), cfg, episodes, seed=11, trajectories=False)
    return result.summary()["targets_explored"]["mean"]


def test_planner_beats_heuristic_beats_random_on_the_kinematic_backend():
    random, heuristic, planner = explored("random"), explored("heuristic"), explored("planner")
    assert explored("zero") == 0.0
    assert heuristic > random + 2 and planner > heuristic + 2, (random, heuristic, planner)


def test_planner_drives_the_mujoco_backend_too():
    assert explored("planner", "mujoco", episodes=1) > explored("random", "mujoco", episodes=1) + 2


def test_planner_collects_every_target_of_an_open_field():
    """With time to spare, the planner's tours visit every reachable target: the episode terminates early."""
    cfg = load_config(None, [*WORLD, "env.num_envs=1", "env.max_steps=200", "env.layout.num_obstacles=0",
                             "env.layout.num_center_obstacles=0"]).env
    record = evaluate(PlannerPolicy(cfg), cfg, 1, seed=2, trajectories=False).records[0]
    assert record["targets_explored"] == record["reachable_targets"] and record["length"] < 200


def test_planner_is_privileged_and_must_be_bound():
    cfg = load_config(None, WORLD).env
    planner = PlannerPolicy(cfg)
    obs = make_env(cfg, autoreset=False).reset(0)
    with pytest.raises(RuntimeError, match="bind"):
        planner.act(obs)


def test_moves_stay_within_the_action_box():
    cfg = load_config(None, WORLD).env
    env = make_env(cfg, autoreset=False)
    for name in SCRIPTED:
        policy = make_scripted(name, cfg, seed=3)
        if name == "planner":
            policy.bind(env)
        obs = env.reset(5)
        for _ in range(5):
            actions = policy.act(obs)
            assert actions.shape == (cfg.num_envs, cfg.num_agents, 2)
            assert np.abs(actions).max() <= cfg.max_action + 1e-6, name
            obs = env.step(actions).obs


def test_the_one_random_policy_is_the_tools_too():
    import mjswarm.learn.policy as learn_policy

    assert not hasattr(learn_policy, "RandomPolicy")  # one random policy, in mjswarm.policies
    policy, config = load_named_policy("random", load_config(None, WORLD).env, seed=1)
    assert isinstance(policy, RandomPolicy) and config is None


def test_eval_cli_runs_scripted_policies_in_the_configured_task(tmp_path, capsys):
    out = tmp_path / "heuristic.json"
    assert eval_main(["heuristic", "--episodes", "2", "--seed", "3", "--set", *WORLD, "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["meta"]["policy"] == "heuristic" and len(data["records"]) == 2
    assert data["meta"]["agents"] == 3
    assert eval_main(["nope-not-a-run", "--episodes", "1"]) == 2
    assert "heuristic|planner" in capsys.readouterr().err


def test_inspect_cli_takes_the_planner(tmp_path):
    out = tmp_path / "planner.json"
    p = subprocess.run([sys.executable, "-m", "mjswarm.cli.inspect", "--policy", "planner", "--set", *WORLD,
                        "--steps", "6", "--json", str(out)], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    steps = json.loads(out.read_text())["steps"]
    assert len(steps) == 6 and sum(sum(s["found"]) for s in steps) > 0
