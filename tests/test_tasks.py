"""Named tasks: the registry, held-out evaluation seeds, mjswarm-tasks, and --task in training and evaluation."""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from mjswarm.tasks import (
    EVAL_CHUNK_STRIDE,
    TASKS,
    TRAIN_RESET_STRIDE,
    available_scenarios,
    get_task,
    task_names,
)
from mjswarm.typedconfig import ConfigError

ROOT = Path(__file__).resolve().parents[1]
POLICY = ROOT / "results" / "baselines" / "policies" / "thesis_rich_ippo_s0.pt"
TINY_TRAIN = ["env.num_envs=2", "algo.batch_size=1400", "train.total_samples=1400", "train.final_eval_episodes=0",
              "train.device=cpu", "train.torch_threads=1", "train.tensorboard=false", "train.progress=false"]
"""One 1,400-sample iteration (2 environments x 7 rovers x 100 steps) on a task's own world."""


def cli(name: str) -> list[str]:
    script = Path(sys.executable).parent / name
    return [str(script)] if script.exists() else [sys.executable, "-m", f"mjswarm.cli.{name.split('-')[1]}"]


def test_the_registry_holds_the_issue_tasks_with_their_settings():
    assert {"thesis_fixed", "thesis_rich", "thesis_rich_mujoco_slide", "thesis_rich_mujoco_diffdrive", "scalability",
            "coverage"} <= set(TASKS)
    for task in TASKS.values():
        task.validate()
    expect = {  # name: (backend, rover, layout, rovers, targets, steps)
        "thesis_fixed": ("kinematic", None, "fixed", 7, 140, 100),
        "thesis_rich": ("kinematic", None, "rich", 7, 140, 100),
        "thesis_rich_mujoco_slide": ("mujoco", "slide", "rich", 7, 140, 100),
        "thesis_rich_mujoco_diffdrive": ("mujoco", "diffdrive", "rich", 7, 140, 100),
        "scalability": ("kinematic", None, "rich", 7, 100, 70),
    }
    for name, (backend, rover, mode, agents, targets, steps) in expect.items():
        env = get_task(name).env_config()
        assert (env.backend, env.layout.mode, env.num_agents, env.layout.num_targets, env.max_steps) == (
            backend, mode, agents, targets, steps), name
        assert rover is None or env.mujoco.rover == rover
        assert get_task(name).scenario == "exploration"
    assert get_task("thesis_rich_mujoco_diffdrive").env_config().mujoco.guidance_period == 1.5
    assert get_task("thesis_rich_mujoco_diffdrive").protocol.episodes < get_task("thesis_rich").protocol.episodes
    scal = get_task("scalability")
    assert scal.protocol.agent_counts[0] == 3 and scal.protocol.agent_counts[-1] == 20
    envs = scal.eval_envs(scal.env_config())
    assert [e.num_agents for _, e in envs] == list(scal.protocol.agent_counts) and envs[0][0] == "n03"


def test_a_task_s_observation_stands_on_the_frozen_preset_not_the_house_recipe():
    """What other libraries train on (a task's environment) keeps the feed-forward preset's policy features when the
    default learner's recipe adds its own (configs/default.yaml's detector and coverage radius)."""
    from mjswarm.config import load_config

    frozen = load_config(ROOT / "configs" / "feedforward.yaml").env.features
    default = load_config(ROOT / "configs" / "default.yaml").env.features
    assert default != frozen  # the recipe reads more than the task gives: a policy brings its own features
    for name in task_names():
        env = get_task(name).env_config()
        assert env.features == frozen, name
        assert get_task(name).config().env.features == default, name  # training on a task: the house recipe


def test_unknown_and_unavailable_tasks_are_clear_errors():
    with pytest.raises(ConfigError, match=r"unknown task 'thesis_rihc'; did you mean 'thesis_rich'\?.*thesis_fixed"):
        get_task("thesis_rihc")
    coverage = get_task("coverage", allow_unavailable=True)
    if "coverage" in available_scenarios():
        assert get_task("coverage").env_config().scenario == "coverage"
    else:
        assert coverage.unavailable and "coverage" not in task_names(available_only=True)
        with pytest.raises(ConfigError, match="needs the 'coverage' scenario"):
            get_task("coverage")


def test_held_out_evaluation_seeds_are_never_training_seeds():
    # the strides the proof rests on are the ones training and evaluation use
    assert f"cfg.train.seed + {TRAIN_RESET_STRIDE:_} * self.counters" in inspect.getsource(
        __import__("mjswarm.learn.trainer", fromlist=["TrainingRun"]).TrainingRun._restore_env)
    from mjswarm.learn import evaluate

    assert f"seed + {EVAL_CHUNK_STRIDE} * chunk" in inspect.getsource(evaluate.evaluate)
    for task in TASKS.values():
        for seed in range(1000):
            task.check_train_seed(seed)
    task = get_task("thesis_rich")
    root = int(task.eval_roots()[5])
    with pytest.raises(ConfigError, match="its first reset would use seed"):
        task.check_train_seed(root)
    with pytest.raises(ConfigError, match="a restart at iteration 3"):
        task.check_train_seed(root - 3 * TRAIN_RESET_STRIDE)


def test_task_keys_cannot_be_overridden():
    task = get_task("thesis_rich")
    task.check_overrides(["env.lidar_noise=0.1", "train.seed=3", "env.layout.seed=2"])
    for item in ("env.num_agents=3", "env.layout={mode: fixed}", "env.max_steps=20"):
        with pytest.raises(ConfigError, match="changes what task 'thesis_rich' fixes"):
            task.check_overrides([item])


def test_mjswarm_tasks_lists_every_task():
    p = subprocess.run([*cli("mjswarm-tasks"), "--json"], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    listed = json.loads(p.stdout)
    assert [t["name"] for t in listed] == list(TASKS)
    assert all({"description", "protocol", "env", "scenario", "available"} <= set(t) for t in listed)
    from mjswarm.cli.tasks import main

    assert main([]) == 0


def test_train_on_a_task(tmp_path: Path, capsys):
    from mjswarm.cli.train import main

    out = tmp_path / "run"
    assert main(["--task", "thesis_fixed", "--out", str(out), "--set", *TINY_TRAIN]) == 0
    env = yaml.safe_load((out / "config.yaml").read_text())["env"]
    assert (env["num_agents"], env["max_steps"], env["layout"]["mode"], env["layout"]["num_targets"]) == (
        7, 100, "fixed", 140)
    assert (out / "policy.pt").is_file()
    assert main(["--task", "thesis_fixed", "--out", str(tmp_path / "x"), "--set", "env.num_agents=3"]) == 2
    assert "changes what task 'thesis_fixed' fixes" in capsys.readouterr().err
    bad_seed = int(get_task("thesis_fixed").eval_roots()[0])
    assert main(["--task", "thesis_fixed", "--out", str(tmp_path / "y"), "--set", f"train.seed={bad_seed}"]) == 2
    assert "held-out evaluation seeds" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_eval_a_committed_policy_on_a_task(tmp_path: Path, capsys):
    from mjswarm.cli.eval import main

    out = tmp_path / "e.json"
    assert main([str(POLICY), "--task", "thesis_rich", "--episodes", "2", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["meta"]["task"] == "thesis_rich" and data["meta"]["seed"] == get_task("thesis_rich").protocol.seed
    assert data["meta"]["task_changes"] == ["--episodes 2"]
    assert len(data["records"]) == 2 and all(r["length"] == 100 and r["total_targets"] == 140 for r in data["records"])
    assert data["summary"]["targets_explored"]["mean"] > 50
    # explicit options still override the protocol, and are still checked
    assert main(["random", "--task", "scalability", "--episodes", "1", "--agents", "4", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["meta"]["agents"] == 4
    assert main([str(POLICY), "--task", "thesis_rich", "--episodes", "0"]) == 2
    assert "--episodes must be >= 1" in capsys.readouterr().err
    assert main(["random", "--task", "thesis_rich", "--config", "quick"]) == 2
    assert "drop --config" in capsys.readouterr().err
