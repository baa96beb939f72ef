"""What clusters do to a run (issue #24): a rollout worker SIGKILLed (the OOM killer) is replaced and the run
completes; SIGTERM (preemption) stops at an iteration boundary with last.pt and metrics.csv agreeing, and the
resumed run equals an uninterrupted one. Real processes and real signals."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import TINY_RUN

from mjswarm.config import load_config
from mjswarm.envs import make_env
from mjswarm.envs.workers import WorkerDied
from mjswarm.learn import trainer

ROOT = Path(__file__).resolve().parents[1]
QUIET = [*TINY_RUN, "train.torch_threads=1", "train.tensorboard=false", "train.progress=false",
         "train.final_eval_episodes=0"]
TIME_COLUMNS = ("samples_per_s", "iter_s", "wall_s")


def rows(run_dir: Path) -> list[dict[str, str]]:
    path = run_dir / "metrics.csv"
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f) if None not in r.values()]


def start_training(out: Path, *sets: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "mjswarm.cli.train", "--config", "configs/default.yaml", "--out", str(out),
           "--set", *QUIET, *sets]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})


def wait_for_rows(proc: subprocess.Popen, out: Path, n: int, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while len(rows(out)) < n:
        assert proc.poll() is None, f"training ended early: {proc.communicate()}"
        assert time.monotonic() < deadline, "training too slow to reach the rows"
        time.sleep(0.02)


def env_workers(pid: int) -> list[int]:
    """Pids of the rollout worker processes of training process ``pid`` (spawned children, not the resource
    tracker)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (entry / "cmdline").read_bytes().decode(errors="replace")
        except (OSError, IndexError, ValueError):
            continue
        if ppid == pid and "spawn_main" in cmdline:
            found.append(int(entry.name))
    return found


def test_a_sigkilled_rollout_worker_is_replaced_and_the_run_completes(tmp_path):
    out = tmp_path / "run"
    proc = start_training(out, "env.workers=2", "train.total_samples=12000", "train.checkpoint_every=5")
    wait_for_rows(proc, out, 3)
    (worker,) = env_workers(proc.pid)
    os.kill(worker, signal.SIGKILL)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert "env worker 1 died (exit code -9)" in err and "restarting it with fresh episodes" in err, err
    table = rows(out)
    assert [int(r["iteration"]) for r in table] == list(range(1, 101))  # the whole budget, no iteration lost
    restarts = [int(r["worker_restarts"]) for r in table]
    assert sum(restarts) == 1 and restarts.index(1) >= 3, restarts
    final = torch.load(out / "checkpoints" / "final.pt", weights_only=True)
    assert final["counters"]["worker_restarts"] == 1 and final["counters"]["samples"] == 12000


def test_workers_that_keep_dying_stop_the_run_cleanly(tmp_path):
    out = tmp_path / "run"
    proc = start_training(out, "env.workers=2", "train.total_samples=60000", "train.checkpoint_every=2",
                          "train.max_worker_restarts=0")
    wait_for_rows(proc, out, 3)
    os.kill(env_workers(proc.pid)[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert "Traceback" not in err
    (line,) = [x for x in err.splitlines() if x.startswith("mjswarm-train:")]
    assert "env worker 1 died (exit code -9)" in line and "train.max_worker_restarts=0" in line, line
    assert "last good checkpoint kept" in line
    assert torch.load(out / "checkpoints" / "last.pt", weights_only=True)["counters"]["iteration"] >= 2


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_pool_restart_gives_the_shard_fresh_episodes_from_the_seed(backend):
    """The restarted shard's environments are those of reset(seed) (their slots of the serial seed tree); the
    other shard goes on as it was."""
    sets = ["env.num_envs=4", "env.num_agents=3", "env.occupancy=raster", f"env.backend={backend}"]
    serial = make_env(load_config("configs/default.yaml", sets).env)
    pool = make_env(load_config("configs/default.yaml", [*sets, "env.workers=2"]).env)
    try:
        pool.reset(1)
        actions = np.full((4, 3, 2), 0.5)
        pool.step(actions)
        os.kill(pool._procs[0].pid, signal.SIGKILL)
        with pytest.raises(WorkerDied) as caught:
            pool.step(actions)
        assert caught.value.shard == 1 and caught.value.exitcode == -9
        obs = pool.restart(1, seed=77)
        fresh = serial.reset(77)
        first, count = pool.shards[1]
        np.testing.assert_array_equal(obs.lidar[first:first + count], fresh.lidar[first:first + count])
        assert np.isfinite(pool.step(actions).obs.lidar).all()
    finally:
        pool.close()
        serial.close()


@pytest.mark.slow  # starts a private Ray instance on loopback (~10-20 s)
def test_a_killed_ray_actor_is_replaced():
    pytest.importorskip("ray")
    sets = ["env.num_envs=4", "env.num_agents=3", "env.workers=2", "env.ray=local"]
    serial = make_env(load_config("configs/default.yaml", sets[:2]).env)
    pool = make_env(load_config("configs/default.yaml", sets).env)
    try:
        pool.reset(1)
        actions = np.full((4, 3, 2), 0.5)
        pids = pool.pids()
        assert len(set(pids)) == 2 and os.getpid() not in pids
        assert [r["gl_contexts"] for r in pool.resources()] == [0, 0]  # raster occupancy: no GL
        os.kill(pids[1], signal.SIGKILL)
        with pytest.raises(WorkerDied) as caught:
            for _ in range(50):  # Ray notices the death on the next call
                pool.step(actions)
        assert caught.value.shard == 1
        obs = pool.restart(1, seed=77)
        first, count = pool.shards[1]
        np.testing.assert_array_equal(obs.lidar[first:first + count], serial.reset(77).lidar[first:first + count])
        assert pool.pids()[1] != pids[1] and np.isfinite(pool.step(actions).obs.lidar).all()
    finally:
        pool.close()
        serial.close()


def test_sigterm_between_checkpoints_writes_that_iteration_and_resumes_bit_identically(tmp_path):
    out, whole = tmp_path / "preempted", tmp_path / "whole"
    proc = start_training(out, "train.total_samples=120000", "train.checkpoint_every=1000")
    wait_for_rows(proc, out, 3)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "SIGTERM received" in err and "SIGTERM: stopped after iteration" in err, err
    done = len(rows(out))
    last = torch.load(out / "checkpoints" / "last.pt", weights_only=True)
    assert last["counters"]["iteration"] == done >= 3  # the metrics rows and the checkpoint agree
    budget = [f"train.total_samples={120 * (done + 3)}"]
    trainer.train(load_config("configs/default.yaml", [*QUIET, "train.checkpoint_every=1000", *budget]), whole)
    from mjswarm.cli.train import main

    assert main(["--resume", str(out), "--set", *budget]) == 0
    a = torch.load(whole / "checkpoints" / "final.pt", weights_only=True)
    b = torch.load(out / "checkpoints" / "final.pt", weights_only=True)
    for net in ("actor", "critic"):
        for k, v in a["learner"][net].items():
            assert torch.equal(v, b["learner"][net][k]), (net, k)
    strip = lambda table: [{k: v for k, v in r.items() if k not in TIME_COLUMNS} for r in table]  # noqa: E731
    assert strip(rows(whole)) == strip(rows(out))


def test_a_second_signal_acts_at_once_and_the_old_handlers_come_back():
    from mjswarm.learn.preemption import stop_on_signals

    seen = []
    old = signal.signal(signal.SIGUSR1, lambda signum, frame: seen.append(signum))
    term = signal.getsignal(signal.SIGTERM)  # SIG_DFL, or what a library installed (Ray does, once started)
    try:
        with stop_on_signals() as stop:
            assert not stop
            signal.raise_signal(signal.SIGUSR1)
            assert stop.signum == signal.SIGUSR1 and seen == []  # the first one asks for a graceful stop
            signal.raise_signal(signal.SIGTERM)
            assert stop.signum == signal.SIGUSR1  # another kind of signal does not change the request
            signal.raise_signal(signal.SIGUSR1)
            assert seen == [signal.SIGUSR1]  # the second one went to the handler that was there before
        signal.raise_signal(signal.SIGUSR1)
        assert seen == [signal.SIGUSR1] * 2
        assert signal.getsignal(signal.SIGTERM) == term
    finally:
        signal.signal(signal.SIGUSR1, old)


# ---------------------------------------------------------------------------------------------- mjswarm-ablate
def tiny_grid(tmp: Path, samples: int) -> Path:
    import yaml

    overrides = {"env.num_envs": 2, "env.num_agents": 3, "env.max_steps": 12, "env.layout.map_size": [40.0, 40.0],
                 "env.layout.num_targets": 30, "env.layout.num_obstacles": 3, "env.layout.spawn_radius": 5.0,
                 "env.layout.center_obstacle_radius": 10.0, "env.layout.num_center_obstacles": 1,
                 "env.grid_cells": [40, 40], "env.occupancy_grid": False, "algo.name": "ippo",
                 "algo.batch_size": 72, "algo.minibatches": 1, "train.device": "cpu", "train.checkpoint_every": 1000}
    grid = {"name": "tiny", "overrides": overrides, "seeds": [0, 1],
            "axes": [{"name": "agents", "stage": "eval", "values": {"n3": {}}}],
            "budgets": {"train_samples": samples, "eval_episodes": 2, "eval_num_envs": 2, "torch_threads": 1}}
    path = tmp / "tiny.yaml"
    path.write_text(yaml.safe_dump(grid, sort_keys=False))
    return path


def start_grid(grid: Path, out: Path, *args: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "mjswarm.cli.ablate", str(grid), "--out", str(out), "--workers", "1", *args]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})


def test_a_grid_cell_whose_process_dies_runs_again_from_its_checkpoint(tmp_path):
    grid, out = tiny_grid(tmp_path, 72 * 400), tmp_path / "out"
    proc = start_grid(grid, out)
    run = out / "runs" / "train.kinematic.s0"
    wait_for_rows(proc, run, 3)
    (cell_process,) = env_workers(proc.pid)
    os.kill(cell_process, signal.SIGKILL)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    assert "train.kinematic.s0: worker lost" in err and "running it again (retry 1 of 2" in err, err
    import json

    record = json.loads((out / "cells" / "train.kinematic.s0.json").read_text())
    assert record["status"] == "ok" and record["result"]["samples"] == 72 * 400
    assert len(list((out / "cells").glob("*.json"))) == 4  # 2 trainings, 2 evaluations: the grid completed


def test_sigterm_stops_a_grid_with_its_finished_cells_recorded_and_resume_completes_it(tmp_path):
    import json

    grid, out = tiny_grid(tmp_path, 72 * 400), tmp_path / "out"
    proc = start_grid(grid, out)
    first = out / "cells" / "train.kinematic.s0.on-kinematic.agents=n3.json"
    run = out / "runs" / "train.kinematic.s1"
    deadline = time.monotonic() + 300
    while not (first.is_file() and len(rows(run)) >= 3):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)  # the driver only: it passes the stop on to the training in flight
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "grid stopped with 2 cells finished and recorded, 2 left" in err, err
    assert sorted(p.name for p in (out / "cells").glob("*.json")) == [
        "train.kinematic.s0.json", "train.kinematic.s0.on-kinematic.agents=n3.json"]
    last = torch.load(run / "checkpoints" / "last.pt", weights_only=True)
    assert last["counters"]["iteration"] == len(rows(run)) >= 3  # the training wrote the iteration it finished
    proc = start_grid(grid, out, "--resume")
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    record = json.loads((out / "cells" / "train.kinematic.s1.json").read_text())
    assert record["status"] == "ok" and record["result"]["resumed"] is True
