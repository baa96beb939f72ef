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


STUDY_POLICIES = sorted(p for p in ROOT.glob("results/*/policies/*.pt")
                        if p.parts[-3] not in ("baselines", "benchmarl"))
"""Policies a study commits beside its results (the baselines' are the manifest's; BenchMARL's have their own
loader, tests/test_benchmarl.py)."""


@pytest.mark.parametrize("path", STUDY_POLICIES, ids=lambda p: f"{p.parts[-3]}/{p.stem}")
def test_committed_study_policy_loads_and_runs_one_episode(path: Path, tmp_path: Path):
    assert path.stat().st_size < 1_000_000, "commit actor-only policy files, not training checkpoints"
    out = tmp_path / "eval.json"
    assert eval_main([str(path), "--task", "thesis_rich", "--episodes", "1", "--seed", "3", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["summary"]["targets_explored"]["mean"] > 20


def test_policy_files_are_actor_only(tmp_path: Path):
    import torch

    for run in RUNS:
        data = torch.load(ROOT / run["checkpoint"], weights_only=True)
        assert data["format"] == POLICY_FORMAT and "learner" not in data


@pytest.mark.slow
def test_export_writes_policies_manifest_and_an_unseen_check(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """scripts/export_baselines.py over a tiny grid trained by mjswarm-ablate: the actor-only policy, a manifest
    whose train command, curve flatness and evaluations are filled in, the unseen-layout check run by the command it
    records, and the table read back."""
    import sys

    import yaml

    from mjswarm.cli.ablate import main as ablate_main

    tiny = {"env.num_envs": 2, "env.num_agents": 3, "env.max_steps": 12, "env.occupancy_grid": False,
            "algo.name": "ippo", "algo.batch_size": 72, "algo.minibatches": 1, "train.device": "cpu",
            "train.checkpoint_every": 5}
    grid = {"name": "tiny_baselines", "description": "tiny export test", "base": str(ROOT / "configs/ippo.yaml"),
            "overrides": tiny, "train_backends": ["kinematic"], "eval_backends": ["kinematic"], "seeds": [0],
            "axes": [{"name": "algo", "stage": "train", "values": {"ippo": {}}}],
            "budgets": {"train_samples": 1800, "eval_episodes": 2, "eval_num_envs": 2, "eval_seed": 7}}
    path, out = tmp_path / "grid.yaml", tmp_path / "out"
    path.write_text(yaml.safe_dump(grid, sort_keys=False))
    monkeypatch.setattr(sys, "argv", ["mjswarm-ablate", str(path), "--out", str(out), "--workers", "1"])
    assert ablate_main() == 0
    monkeypatch.syspath_prepend(str(ROOT / "scripts"))
    import export_baselines

    export_baselines.main(["--grid", str(path), "--out", str(out), "--check-seed", "11"])
    (run,) = json.loads((out / "manifest.json").read_text())["runs"]
    assert load_policy(out / "policies" / "thesis_rich_ippo_s0.pt").config.train.seed == 0
    assert run["command"].startswith("mjswarm-train --config configs/ippo.yaml --set ")
    assert "train.total_samples=1800" in run["command"] and "env.num_agents=3" in run["command"]
    assert set(run["curve_flat"]) == {"last_tenth", "previous_tenth", "change"}
    assert run["eval"]["kinematic"]["episodes"] == 2
    unseen = run["eval"]["kinematic_unseen"]
    assert unseen["episodes"] == 100 and unseen["command"].endswith("--task thesis_rich --seed 11")
    assert unseen["seed"] == 11
    assert 0 < unseen["targets_explored"] < 140
    table = (out / "baselines.md").read_text()
    assert "targets (kinematic, unseen layouts)" in table and "--seed 11" in table
