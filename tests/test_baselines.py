"""Every committed policy still loads and runs: results/baselines/manifest.json, through mjswarm-eval.

A refactor that changes the actor, the policy input or the checkpoint format breaks these tests
instead of silently orphaning the committed baselines.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mjswarm.cli.eval import main as eval_main
from mjswarm.learn.checkpoint import POLICY_FORMAT
from mjswarm.learn.policy import load_policy

ROOT = Path(__file__).resolve().parents[1]
MANIFEST = ROOT / "results" / "baselines" / "manifest.json"
RUNS = json.loads(MANIFEST.read_text())["runs"] if MANIFEST.is_file() else []
KEYS = {"task", "algo", "seed", "checkpoint", "agent_samples", "wall_s", "command"}


def test_manifest_lists_both_algorithms_with_three_seeds():
    assert MANIFEST.is_file(), "results/baselines/manifest.json is missing"
    for run in RUNS:
        assert KEYS <= set(run), f"manifest entry lacks {KEYS - set(run)}"
        assert run["algo"] in ("mappo", "ippo") and isinstance(run["seed"], int)
        assert run["command"].startswith("mjswarm-train ")
    seeds = {algo: sorted(r["seed"] for r in RUNS if r["algo"] == algo) for algo in ("mappo", "ippo")}
    assert all(len(s) >= 3 for s in seeds.values()), seeds


@pytest.mark.parametrize("run", RUNS, ids=[Path(r["checkpoint"]).stem for r in RUNS])
def test_committed_policy_loads_and_runs_one_episode(run, tmp_path: Path):
    path = ROOT / run["checkpoint"]
    assert path.stat().st_size < 1_000_000, "commit actor-only policy files, not training checkpoints"
    policy = load_policy(path)
    assert policy.config.algo.name == run["algo"] and policy.config.train.seed == run["seed"]
    out = tmp_path / "eval.json"
    rc = eval_main([str(path), "--episodes", "1", "--seed", "3", "--agents", "7", "--targets", "140", "--steps", "100",
                    "--layout", "rich", "--backend", "kinematic", "--json", str(out)])
    assert rc == 0
    summary = json.loads(out.read_text())["summary"]
    assert summary["targets_explored"]["mean"] > 20  # random actions find ~10: a trained policy must beat that


@pytest.mark.slow
def test_committed_policy_runs_on_mujoco(tmp_path: Path):
    assert RUNS, "no committed policies"
    path = ROOT / RUNS[0]["checkpoint"]
    out = tmp_path / "eval.json"
    rc = eval_main([str(path), "--episodes", "1", "--seed", "3", "--agents", "7", "--targets", "140", "--steps", "100",
                    "--layout", "rich", "--backend", "mujoco", "--json", str(out)])
    assert rc == 0
    assert json.loads(out.read_text())["meta"]["backend"] == "mujoco"


def test_policy_files_are_actor_only(tmp_path: Path):
    import torch

    for run in RUNS:
        data = torch.load(ROOT / run["checkpoint"], weights_only=True)
        assert data["format"] == POLICY_FORMAT and "learner" not in data
