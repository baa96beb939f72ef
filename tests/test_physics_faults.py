"""Physics faults (issue #11): MuJoCo blow-ups are detected inside every guidance step, insane masses
and gains are refused, and physics resets show in mjswarm-inspect's JSON, mjswarm-eval's table and
summary, metrics.csv, and stop a training run whose resets exceed env.mujoco.max_reset_fraction."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import TINY_RUN

from mjswarm.config import ConfigError, load_config
from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco_config import MujocoConfig
from mjswarm.learn import trainer
from mjswarm.learn.checkpoint import save_checkpoint
from mjswarm.learn.ppo import PPO

ROOT = Path(__file__).resolve().parents[1]
MUJOCO = ["env.backend=mujoco", "env.occupancy=raster"]
RESETTING = [*MUJOCO, "env.mujoco.runaway_speed=0.001"]  # any motion counts as diverged physics


@pytest.mark.parametrize("mass", [1.0e-6, 1.0e-3, 1.0e-2])
def test_light_rover_blow_up_never_leaves_the_map(monkeypatch, mass):
    """Before: 1e-6 kg put rovers at +-450,000 m with no reset; 1e-3 and 1e-2 left the map too."""
    monkeypatch.setattr(MujocoConfig, "validate", lambda self: None)  # what validation now refuses
    cfg = EnvConfig(backend="mujoco", num_envs=1, num_agents=3, occupancy="raster")
    cfg.layout.num_targets = 20
    cfg.mujoco.rover_mass = mass
    env = make_env(cfg)
    try:
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        resets = 0
        for _ in range(10):
            r = env.step(rng.uniform(-1, 1, (1, 3, 2)))
            resets += int(r.info["physics_reset"][0])
            assert ((r.obs.positions >= 0) & (r.obs.positions <= 100)).all()
        assert resets > 0
        assert env.last_unstable_reasons[0]
    finally:
        env.close()


@pytest.mark.parametrize("setting, field", [
    ("env.mujoco.rover_mass=1.0e-6", "env.mujoco.rover_mass"),
    ("env.mujoco.rover_mass=0.2", "env.mujoco.kp"),  # a sane mass, but the servo is too fast for the timestep
    ("env.mujoco.kp=1.0e+9", "env.mujoco.kp"),
    ("env.mujoco.force_limit=1.0e+12", "env.mujoco.force_limit"),
    ("env.mujoco.guidance_period=.inf", "env.mujoco.guidance_period"),
    ("env.mujoco.wheel_gain=1.0e+9", "env.mujoco.wheel_gain"),
])
def test_insane_masses_and_gains_are_refused(setting, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_config(None, [setting])


def test_slide_rover_accepts_a_coarse_timestep():
    """control_period is a diffdrive setting: it no longer caps the slide rover's timestep at 0.02."""
    cfg = load_config(None, ["env.mujoco.timestep=0.05", "env.mujoco.guidance_period=0.5"])
    assert cfg.env.mujoco.physics_timestep == 0.05
    with pytest.raises(ConfigError, match="env.mujoco.control_period"):
        load_config(None, ["env.mujoco.rover=diffdrive", "env.mujoco.timestep=0.05", "env.mujoco.control_period=0.02"])


def test_diffdrive_control_period_is_a_multiple_of_the_timestep():
    """A period that is no multiple of the step would run rounded, off a finer simulation's update times."""
    with pytest.raises(ConfigError, match="env.mujoco.control_period: must be a multiple"):
        load_config(None, ["env.mujoco.rover=diffdrive", "env.mujoco.timestep=0.008"])
    cfg = load_config(None, ["env.mujoco.rover=diffdrive", "env.mujoco.timestep=0.004"])
    assert cfg.env.mujoco.control_substeps == 25


def run_cli(module: str, args: list[str], monkeypatch, capsys) -> tuple[int, str, str]:
    mod = __import__(f"mjswarm.cli.{module}", fromlist=["main"])
    monkeypatch.setattr(sys, "argv", [f"mjswarm-{module}", *args])
    rc = mod.main() if module == "inspect" else mod.main(args)
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_inspect_json_shows_physics_resets(tmp_path, monkeypatch, capsys):
    js = tmp_path / "i.json"
    sets = [a for s in RESETTING for a in ("--set", s)]
    rc, _, err = run_cli("inspect", [*sets, "--set", "env.num_agents=3", "--steps", "3", "--json", str(js)],
                         monkeypatch, capsys)
    assert rc == 0, err
    data = json.loads(js.read_text())
    assert data["physics_resets"] >= 1 and data["steps"][0]["physics_reset"] is True
    assert "runaway" in data["physics_reset_reasons"][0]
    assert "physics diverged" in err


def policy_checkpoint(tmp_path: Path, sets: list[str]) -> Path:
    cfg = load_config(None, [*TINY_RUN, *sets])
    learner = PPO(cfg.algo, cfg.env)
    path = tmp_path / "p.pt"
    save_checkpoint(path, trainer.config_yaml(cfg), learner.state_dict(), {"iteration": 0})
    return path


def test_eval_table_and_summary_show_physics_resets(tmp_path, capsys):
    from mjswarm.cli.eval import main

    path = policy_checkpoint(tmp_path, RESETTING)
    js = tmp_path / "e.json"
    assert main([str(path), "--episodes", "2", "--json", str(js)]) == 0
    out = capsys.readouterr()
    assert "physics_resets" in out.out.splitlines()[0] and "physics resets 2" in out.out
    assert "2 of 2 episodes ended in a physics reset" in out.err
    data = json.loads(js.read_text())
    assert data["summary"]["physics_resets"]["mean"] == 1.0


def test_training_with_resets_every_episode_stops(tmp_path, capsys):
    cfg = load_config(ROOT / "configs" / "default.yaml", [*TINY_RUN, *RESETTING, "train.total_samples=1200",
                                                          "train.tensorboard=false", "train.progress=false"])
    with pytest.raises(trainer.PhysicsUnstable, match=r"finished episodes ended in a physics reset.*reset_fraction"):
        trainer.train(cfg, tmp_path / "run")
    with open(tmp_path / "run" / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and float(rows[0]["physics_resets"]) == 1.0
    # the same through the console script: exit status 3 and one clear line
    from mjswarm.cli.train import main

    assert main(["--config", "configs/default.yaml", "--out", str(tmp_path / "run2"), "--set", *TINY_RUN,
                 *RESETTING, "train.progress=false", "train.tensorboard=false"]) == 3
    assert "ended in a physics reset" in capsys.readouterr().err
    # a limit of 1.0 never stops
    cfg = load_config(ROOT / "configs" / "default.yaml", [*TINY_RUN, *RESETTING, "train.total_samples=120",
                                                          "env.mujoco.max_reset_fraction=1.0",
                                                          "train.tensorboard=false", "train.progress=false"])
    trainer.train(cfg, tmp_path / "run3")
    assert torch.load(tmp_path / "run3" / "checkpoints" / "final.pt", weights_only=True)["counters"]["iteration"] == 1


def _screen_reference(world, states: np.ndarray) -> np.ndarray:
    """The guidance step's fault screen written over NumPy arrays (``RoverJoints.poses_in``), as it was."""
    suspect = ~np.isfinite(states).all(axis=(1, 2))
    xy, z, speed = world.index.rovers.poses_in(states, world.model.nq)
    suspect |= (speed > world.cfg.runaway_speed).any(axis=(1, 2))
    w, h = world.map_size
    suspect |= ((xy[..., 0] < 0) | (xy[..., 0] > w) | (xy[..., 1] < 0) | (xy[..., 1] > h)).any(axis=(1, 2))
    if z is not None and world.terrain is None:
        suspect |= (z < 0.0).any(axis=(1, 2))
    if world.terrain is not None:  # World._fault's depth under the surface
        suspect |= (world.terrain.height_at(xy) - z > 0.0).any(axis=(1, 2))
    return suspect


@pytest.mark.parametrize("rover, world", [("slide", "flat"), ("diffdrive", "flat"), ("slide", "terrain"),
                                          ("diffdrive", "terrain")])
def test_compiled_fault_screen_flags_what_the_numpy_screen_flags(rover, world):
    """native_steps.screen_faults (what each world's physics loop runs on its states) flags exactly the worlds the
    NumPy screen flags: a non-finite value, a runaway rover, one off the map or under the ground (on terrain: under
    its world's surface), at any physics step; the chunk's start state (row 0, not a step's) is not looked at."""
    from mjswarm.envs.mujoco.guidance import run_chunk
    from mjswarm.envs.mujoco.native_steps import screen_faults

    cfg = EnvConfig(backend="mujoco", num_envs=1, num_agents=3, occupancy="raster")
    cfg.layout.num_targets = 10
    cfg.mujoco.rover = rover
    cfg.mujoco.world = world
    env = make_env(cfg)
    try:
        env.reset(seed=0)
        env.step(np.full((1, 3, 2), 1.0))
        world = env.worlds[0]
        base = run_chunk(world, world.handles[None], world._chunk).states[0, 1:]  # [T, nstate] of real physics steps
        rovers, nq = world.index.rovers, world.model.nq
        rng = np.random.default_rng(0)
        batch = np.repeat(base[None], 40, axis=0)
        for a in range(1, 40):  # world 0 stays healthy; the others get one fault each, some at the threshold
            t, i = rng.integers(base.shape[0]), rng.integers(3)
            kind = a % 5
            if kind == 0:
                batch[a, t, rng.integers(base.shape[1])] = np.nan
            elif kind == 1:
                batch[a, t, 1 + nq + rovers.dof[i]] = cfg.mujoco.runaway_speed * rng.choice([0.999, 1.0, 1.001])
            elif kind == 2:
                batch[a, t, 1 + rovers.qpos[i]] = rng.choice([-1e-9, 0.0, 100.0, 100.0 + 1e-9])
            elif kind == 3:
                batch[a, t, 2 + rovers.qpos[i]] = -rng.uniform(0, 60)
            else:
                batch[a, t, 3 + rovers.qpos[i]] = -rng.uniform(0, 1)
        expected = _screen_reference(world, batch)
        assert not expected[0] and expected.sum() > 10
        start = np.full((len(batch), 1, batch.shape[2]), np.nan)  # row 0: run_chunk's state before the steps
        screened = screen_faults(np.concatenate([start, batch], axis=1), world.screen,
                                 np.repeat(world.handles[None], len(batch), axis=0))
        assert np.array_equal(screened, expected)
    finally:
        env.close()


def test_one_tipped_rover_in_a_short_iteration_does_not_stop_training(tmp_path):
    """The physics check judges the last finished episodes together: one reset among them (an iteration of a slow
    rung may finish a single episode) is under the limit, a window over it stops the run, and before the window
    is full only episodes that all reset do."""
    from collections import deque

    cfg = load_config(None, [*TINY_RUN, *MUJOCO])
    recent: deque[bool] = deque(maxlen=trainer.RESET_WINDOW)
    ok, reset = {"physics_resets": 0}, {"physics_resets": 1}
    last = tmp_path / "last.pt"
    trainer._check_physics(cfg, None, recent, [reset], 1, last)  # 1 of 1, but too few to judge
    trainer._check_physics(cfg, None, recent, [ok] * 18, 2, last)
    trainer._check_physics(cfg, None, recent, [reset], 3, last)  # 2 of the last 20
    with pytest.raises(trainer.PhysicsUnstable, match=r"5 of the last 20 finished episodes"):
        trainer._check_physics(cfg, None, recent, [reset] * 4, 4, last)  # the window drops 1 reset, 3 fine
    early: deque[bool] = deque(maxlen=trainer.RESET_WINDOW)
    trainer._check_physics(cfg, None, early, [reset, reset], 1, last)
    with pytest.raises(trainer.PhysicsUnstable, match=r"3 of the last 3 finished episodes"):
        trainer._check_physics(cfg, None, early, [reset], 2, last)
