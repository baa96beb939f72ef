"""Run-directory reliability of mjswarm-train (issue #11): kills before the first checkpoint, two
processes on one run, metrics.csv and best.pt after a resume, task changes on resume, disk full,
and a resume that is bit-identical to an uninterrupted run. In-process (same code path as the
console script) to keep it fast."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import TINY_RUN

from mjswarm.cli.train import main
from mjswarm.config import load_config
from mjswarm.learn import checkpoint as ckpt_mod
from mjswarm.learn import trainer
from mjswarm.learn.checkpoint import CheckpointError, save_checkpoint
from mjswarm.learn.ppo import PPO, NonFiniteLossError

ROOT = Path(__file__).resolve().parents[1]
QUIET = [*TINY_RUN, "train.torch_threads=1", "train.tensorboard=false", "train.progress=false",
         "train.final_eval_episodes=0"]
TIME_COLUMNS = ("samples_per_s", "iter_s", "wall_s")


@pytest.fixture(autouse=True)
def _at_root(monkeypatch):
    monkeypatch.chdir(ROOT)


def fresh(out: Path, *sets: str) -> list[str]:
    return ["--config", "configs/default.yaml", "--out", str(out), "--set", *QUIET, *sets]


def rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "metrics.csv", newline="") as f:
        return list(csv.DictReader(f))


def iterations(run_dir: Path) -> list[int]:
    return [int(r["iteration"]) for r in rows(run_dir)]


class Killed(BaseException):
    """Stands in for SIGKILL: nothing after it runs (not caught by ``except Exception``)."""


def kill_at_update(monkeypatch, n: int) -> None:
    """Make the n-th PPO.update of this process die like a kill."""
    calls = {"n": 0}
    update = PPO.update

    def dying(self, buf):
        calls["n"] += 1
        if calls["n"] == n:
            raise Killed
        return update(self, buf)

    monkeypatch.setattr(PPO, "update", dying)


def test_killed_before_the_first_checkpoint_leads_forward(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    kill_at_update(monkeypatch, 2)
    with pytest.raises(Killed):
        main(fresh(out, "train.checkpoint_every=10", "train.total_samples=600"))
    monkeypatch.undo()
    monkeypatch.chdir(ROOT)
    assert not (out / "checkpoints" / "last.pt").exists() and iterations(out) == [1]
    # --resume starts the run over from its config.yaml ...
    assert main(["--resume", str(out), "--set", "train.total_samples=240"]) == 0, capsys.readouterr().err
    assert "starting it over" in capsys.readouterr().err
    assert iterations(out) == [1, 2]
    # ... and so does the fresh command, once more killed before a checkpoint
    (out / "checkpoints" / "last.pt").unlink()
    (out / "checkpoints" / "final.pt").unlink()
    assert main(fresh(out, "train.total_samples=120")) == 0, capsys.readouterr().err
    assert iterations(out) == [1]
    # a finished run is still protected from a fresh command
    assert main(fresh(out, "train.total_samples=120")) == 2
    assert "resume it with --resume" in capsys.readouterr().err
    # and a directory that holds no run is named as such
    assert main(["--resume", str(tmp_path / "nothing")]) == 2
    assert "not a run directory" in capsys.readouterr().err


def test_second_process_on_a_run_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(fresh(out, "train.total_samples=120")) == 0
    before = (out / "metrics.csv").read_text()
    with trainer.run_lock(out):  # another process holds the run (flock conflicts across open files)
        assert main(["--resume", str(out), "--set", "train.total_samples=240"]) == 2
        err = capsys.readouterr().err
        assert f"in use by another mjswarm-train (pid {os.getpid()})" in err
        assert "Traceback" not in err
    assert (out / "metrics.csv").read_text() == before
    # the lock dies with its holder: the resume now works
    assert main(["--resume", str(out), "--set", "train.total_samples=240"]) == 0
    assert iterations(out) == [1, 2]


def test_checkpoint_temp_names_are_per_process_and_disk_full_is_one_error(tmp_path, monkeypatch):
    seen = []

    def full_disk(obj, f, *args, **kwargs):
        seen.append(Path(f).name)
        Path(f).write_bytes(b"x" * 1000)  # a partial file, then the disk is full
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ckpt_mod.torch, "save", full_disk)
    with pytest.raises(CheckpointError, match="No space left on device.*|.*previous file is kept"):
        save_checkpoint(tmp_path / "last.pt", "env: {}", {}, {})
    assert seen == [f"last.pt.{os.getpid()}.tmp"]
    assert list(tmp_path.iterdir()) == []  # no .tmp left behind


def test_disk_full_during_training_is_one_line(tmp_path, monkeypatch, capsys):
    def full_disk(obj, f, *args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ckpt_mod.torch, "save", full_disk)
    assert main(fresh(tmp_path / "run", "train.total_samples=120")) == 2
    err = capsys.readouterr().err.strip()
    assert "No space left on device" in err and len(err.splitlines()) == 2  # "run directory: ..." + the error
    assert not list((tmp_path / "run" / "checkpoints").glob("*.tmp"))


def test_metrics_rewrite_is_atomic_and_drops_a_cut_row(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    assert main(fresh(out, "train.total_samples=240", "train.checkpoint_every=1")) == 0
    # a kill in the middle of appending row 3, after checkpoint 2
    with open(out / "metrics.csv", "a") as f:
        f.write("3,360,1")
    replaced = []
    real_replace = os.replace
    monkeypatch.setattr(trainer.os, "replace", lambda a, b: (replaced.append((Path(a).name, Path(b).name)),
                                                              real_replace(a, b)))
    assert main(["--resume", str(out), "--set", "train.total_samples=360"]) == 0, capsys.readouterr().err
    assert (f"metrics.csv.{os.getpid()}.tmp", "metrics.csv") in replaced  # renamed into place, never rewritten
    assert iterations(out) == [1, 2, 3]


def test_best_pt_never_comes_from_a_discarded_iteration(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(fresh(out, "train.total_samples=240", "train.checkpoint_every=1")) == 0
    best = torch.load(out / "checkpoints" / "best.pt", weights_only=True)
    last = torch.load(out / "checkpoints" / "last.pt", weights_only=True)
    assert best["counters"]["iteration"] <= last["counters"]["iteration"]
    # a kill between writing best.pt and last.pt: best.pt is newer than the resume point
    best["counters"]["iteration"] = 99
    torch.save(best, out / "checkpoints" / "best.pt")
    assert main(["--resume", str(out), "--set", "train.total_samples=360"]) == 0
    assert "removed" in capsys.readouterr().err
    kept = out / "checkpoints" / "best.pt"
    assert not kept.exists() or torch.load(kept, weights_only=True)["counters"]["iteration"] <= 3


def test_resume_refuses_task_and_learner_changes(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(fresh(out, "train.total_samples=120")) == 0
    before = (out / "metrics.csv").read_text()
    assert main(["--resume", str(out), "--set", "env.num_agents=2", "env.reward_type=global"]) == 2
    err = capsys.readouterr().err
    assert "cannot change" in err and "env.num_agents: 3 -> 2" in err and "env.reward_type" in err
    assert main(["--resume", str(out), "--set", "algo.clip=0.3"]) == 2
    assert "algo.clip: 0.2 -> 0.3" in capsys.readouterr().err
    assert (out / "metrics.csv").read_text() == before
    assert main(["--resume", str(out), "--set", "train.total_samples=240"]) == 0  # a budget change is fine
    assert iterations(out) == [1, 2]


def test_nan_stop_keeps_the_last_good_checkpoint(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    assert main(fresh(out, "train.total_samples=120")) == 0

    def diverge(self, buf):
        raise NonFiniteLossError("actor loss is nan")

    monkeypatch.setattr(PPO, "update", diverge)
    assert main(["--resume", str(out), "--set", "train.total_samples=1000"]) == 3
    assert "last good checkpoint kept" in capsys.readouterr().err
    assert torch.load(out / "checkpoints" / "last.pt", weights_only=True)["counters"]["iteration"] == 1


@pytest.mark.parametrize(
    ("config", "extra"),
    [("configs/default.yaml", []),
     ("configs/default.yaml", ["env.action_latency=2"]),
     # the actor's memory and the swarm's target memory carried over
     ("configs/ippo.yaml", ["algo.actor_memory=gru", "algo.bptt_steps=8", "env.features.target_memory=true"]),
     ("configs/mujoco/slide.yaml", ["env.mujoco.workers=1"]),  # rendered occupancy: marker state matters
     ("configs/mujoco/diffdrive.yaml", ["env.occupancy=raster", "env.num_envs=1"]),
     ("configs/mujoco/terrain.yaml", ["env.mujoco.workers=1", "env.occupancy=raster"]),  # the heightfield rung
     # every world of one batched MuJoCo Warp model (compiles Warp's kernels on first use: slow)
     pytest.param("configs/mujoco/slide.yaml", ["env.backend=warp", "env.occupancy=raster"],
                  marks=pytest.mark.slow),
     pytest.param("configs/mujoco/terrain.yaml", ["env.backend=warp", "env.occupancy=raster"],
                  marks=pytest.mark.slow)],
    ids=["kinematic", "kinematic-latency", "kinematic-memories",
         "mujoco-slide-rendered", "mujoco-diffdrive", "mujoco-slide-terrain", "warp-slide", "warp-slide-terrain"],
)
def test_resume_is_bit_identical(tmp_path, config, extra):
    # rich layouts, coverage memory, LIDAR noise; 30-step episodes straddle the 20-step iterations
    sets = [*QUIET, "train.checkpoint_every=1", "env.lidar_noise=0.05", "env.max_steps=30", *extra]
    cfg = load_config(config, [*sets, "train.total_samples=480"])
    half = load_config(config, [*sets, "train.total_samples=240"])
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    trainer.train(cfg, whole)
    trainer.train(half, parts)
    trainer.train(cfg, parts, resume=True)
    a = torch.load(whole / "checkpoints" / "final.pt", weights_only=True)
    b = torch.load(parts / "checkpoints" / "final.pt", weights_only=True)
    for net in ("actor", "critic"):
        for k, v in a["learner"][net].items():
            assert torch.equal(v, b["learner"][net][k]), (net, k)
    for k, v in a["env"]["env"]["arrays"].items():
        assert torch.equal(v, b["env"]["env"]["arrays"][k]), k
    assert a["env"]["env"]["rngs"] == b["env"]["env"]["rngs"]
    ra, rb = rows(whole), rows(parts)
    assert [{k: v for k, v in r.items() if k not in TIME_COLUMNS} for r in ra] == [
        {k: v for k, v in r.items() if k not in TIME_COLUMNS} for r in rb
    ]
    assert np.isfinite([float(r["return"]) for r in ra if r["return"]]).all()


def test_init_from_starts_a_run_from_another_runs_networks(tmp_path, monkeypatch, capsys):
    """train.init_from (fine-tuning): the first update starts from the source run's actor, critic and value
    normaliser (a policy file gives the actor alone); networks of another shape are one clear error."""
    budget = "train.total_samples=240"
    assert main(fresh(tmp_path / "src", budget)) == 0
    final = tmp_path / "src" / "checkpoints" / "final.pt"
    source = torch.load(final, weights_only=True)["learner"]
    seen: list[dict] = []
    update = PPO.update

    def first_update(self, buf):
        if not seen:
            seen.append({"actor": {k: v.clone() for k, v in self.actor.state_dict().items()},
                         "critic": {k: v.clone() for k, v in self.critic.state_dict().items()},
                         "value_norm": {k: v.clone() for k, v in self.value_norm.state_dict().items()}})
        return update(self, buf)

    monkeypatch.setattr(PPO, "update", first_update)
    assert main(fresh(tmp_path / "tuned", budget, f"train.init_from={final}")) == 0
    for part in ("actor", "critic", "value_norm"):
        for key, value in source[part].items():
            assert torch.equal(seen[0][part][key], value), (part, key)
    seen.clear()
    assert main(fresh(tmp_path / "from_policy", budget, f"train.init_from={tmp_path / 'src' / 'policy.pt'}")) == 0
    assert all(torch.equal(seen[0]["actor"][k], v) for k, v in source["actor"].items())
    assert not all(torch.equal(seen[0]["critic"][k], v) for k, v in source["critic"].items())
    capsys.readouterr()
    assert main(fresh(tmp_path / "other", budget, f"train.init_from={final}", "algo.actor_hidden=[16]")) != 0
    assert "train.init_from" in capsys.readouterr().err
