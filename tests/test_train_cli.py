"""mjswarm-train as a subprocess: a tiny run, kill-and-resume, bad input."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import torch
from helpers import TINY_RUN

ROOT = Path(__file__).resolve().parents[1]
TINY = [*TINY_RUN, "train.checkpoint_every=1", "train.torch_threads=1"]


def cli(name: str) -> list[str]:
    script = Path(sys.executable).parent / name
    return [str(script)] if script.exists() else [sys.executable, "-m", f"mjswarm.cli.{name.split('-')[1]}"]


def run(args: list[str], timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([*cli("mjswarm-train"), *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def iterations(run_dir: Path) -> list[int]:
    with open(run_dir / "metrics.csv", newline="") as f:
        return [int(r["iteration"]) for r in csv.DictReader(f)]


def test_tiny_run_writes_the_run_directory(tmp_path: Path):
    out = tmp_path / "run"
    p = run(["--config", "configs/default.yaml", "--set", *TINY, "train.total_samples=360",
             "train.final_eval_episodes=2", "--out", str(out)])
    assert p.returncode == 0, p.stderr
    assert "sample/s" in p.stderr  # tqdm bar with throughput
    for name in ("config.yaml", "metrics.csv", "learning_curve.png", "eval.json", "trace.png",
                 "checkpoints/last.pt", "checkpoints/final.pt"):
        assert (out / name).is_file(), name
    assert any((out / "tb").glob("events.out.tfevents.*"))
    assert iterations(out) == [1, 2, 3]
    with open(out / "metrics.csv", newline="") as f:
        row = list(csv.DictReader(f))[-1]
    for col in ("env_steps", "episodes", "return", "targets_explored", "agent_collisions", "obstacle_collisions",
                "actor_loss", "critic_loss", "approx_kl", "clip_frac", "explained_variance", "samples_per_s"):
        assert row[col] != "", col
    assert int(row["samples"]) == 360 and int(row["env_steps"]) == 120
    ckpt = torch.load(out / "checkpoints" / "final.pt", weights_only=True)
    assert "env:" in ckpt["config"] and ckpt["counters"]["iteration"] == 3
    # policy.pt: the same actor, without optimiser states or critic, a fraction of the size
    from mjswarm.envs import make_env
    from mjswarm.learn.policy import load_policy

    assert (out / "policy.pt").stat().st_size < (out / "checkpoints" / "final.pt").stat().st_size / 3
    final, small = load_policy(out / "checkpoints" / "final.pt"), load_policy(out / "policy.pt")
    obs = make_env(final.config.env).reset(5)
    assert (final.act(obs) == small.act(obs)).all()


def test_kill_and_resume(tmp_path: Path):
    out = tmp_path / "run"
    args = ["--config", "configs/default.yaml", "--set", *TINY, "train.total_samples=1000000", "--out", str(out)]
    proc = subprocess.Popen([*cli("mjswarm-train"), *args], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    last = out / "checkpoints" / "last.pt"
    try:
        deadline = time.time() + 90
        while time.time() < deadline:
            if last.exists() and (out / "metrics.csv").exists() and len(iterations(out)) >= 3:
                break
            time.sleep(0.2)
        else:
            raise AssertionError("no checkpoint appeared")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # a real, unclean kill
        proc.wait()
    k = torch.load(last, weights_only=True)["counters"]["iteration"]
    assert k >= 1
    assert iterations(out)[:k] == list(range(1, k + 1))
    p = run(["--resume", str(out), "--set", f"train.total_samples={(k + 3) * 120}"])
    assert p.returncode == 0, p.stderr
    assert iterations(out) == list(range(1, k + 4))  # continues, no duplicate iterations
    done = torch.load(last, weights_only=True)
    assert done["counters"]["iteration"] == k + 3
    # a diverging update: tests/test_train_resume.py (resume refuses algo.* changes such as the learning rates)


def test_bad_input_fails_before_training(tmp_path: Path, capsys):
    """Same code path as the console script (main), in-process to save start-up time."""
    from mjswarm.cli.train import main

    out = tmp_path / "run"
    base = ["--config", "configs/default.yaml", "--out", str(out), "--set", *TINY]
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        assert main([*base, "env.occupancy_grid=false"]) == 2
        assert "env.occupancy_grid" in capsys.readouterr().err
        assert main([*base, "algo.batch_size=30"]) == 2
        err = capsys.readouterr().err
        assert "algo.batch_size" in err and "one episode" in err
        assert main([*base, "algo.epoch=3"]) == 2
        assert "did you mean 'algo.epochs'" in capsys.readouterr().err
        assert main([*base, "algo.clip=high"]) == 2
        assert "algo.clip: expected a number" in capsys.readouterr().err
        assert not out.exists()
        # resuming from a corrupt checkpoint is a clear error
        (out / "checkpoints").mkdir(parents=True)
        (out / "checkpoints" / "last.pt").write_bytes(b"\x00garbage")
        assert main(["--resume", str(out)]) == 2
        assert "corrupt" in capsys.readouterr().err
    finally:
        os.chdir(cwd)


def test_progress_bar_shows_the_last_finished_episodes_not_nan(tmp_path):
    """30-step episodes over 20-step iterations: every other iteration finishes none; the bar keeps the values
    of the last one that did (metrics.csv keeps its empty cells)."""
    from mjswarm.config import load_config
    from mjswarm.learn.ppo import PPO
    from mjswarm.learn.runlog import RunLog

    cfg = load_config("configs/default.yaml", ["train.progress=true", "train.tensorboard=false"])
    counters = {"iteration": 0, "samples": 0, "env_steps": 0, "episodes": 0, "wall_s": 0.0}
    stats = {"actor_loss": 0.0, "critic_loss": 0.0, "approx_kl": 0.01, "clip_frac": 0.0, "explained_variance": 0.5,
             "action_std": 1.0, "actor_lr": 1e-3}
    log = RunLog(cfg, tmp_path, counters, resume=False, update_stats=PPO.update_stats)
    try:
        counters["iteration"] = 1
        log.iteration(counters, [], stats, 100, 1.0)
        assert "nan" not in log.bar.postfix and "ret=" not in log.bar.postfix
        episode = {"return": 3.5, "targets_explored": 42.0, "agent_collisions": 0.0, "obstacle_collisions": 0.0,
                   "length": 100.0, "physics_resets": 0.0}
        counters["iteration"] = 2
        log.iteration(counters, [episode], stats, 100, 1.0)
        counters["iteration"] = 3
        row = log.iteration(counters, [], stats, 100, 1.0)
        assert "ret=3.5" in log.bar.postfix and "42.0" in log.bar.postfix and "nan" not in log.bar.postfix
        assert row["return"] != row["return"]  # metrics.csv: NaN, written as an empty cell
    finally:
        log.close()
