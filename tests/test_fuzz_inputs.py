"""A table of bad inputs to every console script (issue #11): each must exit non-zero with one
error line on stderr naming the problem, and no traceback; and a table of valid edge cases that
must run. In-process (the console scripts' own ``main``), so a traceback fails the test."""

from __future__ import annotations

import importlib
import pickle
import sys
from pathlib import Path

import pytest
import torch
from helpers import TINY_RUN, TINY_WORLD

from mjswarm.config import load_config
from mjswarm.learn.checkpoint import FORMAT, save_checkpoint
from mjswarm.learn.ppo import PPO
from mjswarm.learn.trainer import config_yaml

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("fuzz")
    f = {"dir": d}

    def put(name: str, data: str | bytes) -> None:
        f[name] = d / name
        (f[name].write_bytes if isinstance(data, bytes) else f[name].write_text)(data)

    put("bad_yaml", "env:\n  num_agents: [3\n")
    put("dup_keys", "env:\n  num_agents: 3\n  num_agents: 5\n")
    put("cycle_a", "base: cycle_b\n")
    put("cycle_b", "base: cycle_a\n")
    put("binary", b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    put("env_scalar", "env: 5\n")
    put("a_file", "not a folder")
    put("empty_grid", "")
    put("nameless_grid", "axes: []\n")
    put("eval_axis_train_key", "name: g\naxes:\n  - name: lr\n    stage: eval\n"
                               "    values: {a: {train.total_samples: 10}, b: {train.total_samples: 20}}\n")
    put("garbage_pt", b"\x00garbage")
    put("broken_rover", '<mujoco><worldbody><body name="rover"><geom name="shell" size="1"</body></worldbody>')
    cfg = load_config(None, TINY_RUN)
    learner = PPO(cfg.algo, cfg.env)
    good = d / "good.pt"
    save_checkpoint(good, config_yaml(cfg), learner.state_dict(), {"iteration": 0})
    f["good_pt"] = good
    for name, payload in {
        "counters_list": {"format": FORMAT, "config": config_yaml(cfg), "learner": {}, "counters": [1, 2]},
        "learner_none": {"format": FORMAT, "config": config_yaml(cfg), "learner": None, "counters": {}},
        "config_bad_yaml": {"format": FORMAT, "config": "env: [", "learner": {}, "counters": {}},
    }.items():
        run = d / name / "checkpoints"
        run.mkdir(parents=True)
        torch.save(payload, run / "last.pt")
        f[name] = d / name
    pickled = d / "pickled" / "checkpoints"
    pickled.mkdir(parents=True)
    with open(pickled / "last.pt", "wb") as fh:
        pickle.dump({"format": FORMAT, "obj": Path("x")}, fh)  # a pickle payload torch refuses with weights_only
    f["pickled"] = d / "pickled"
    return f


def call(tool: str, args: list[str], monkeypatch) -> int:
    mod = importlib.import_module(f"mjswarm.cli.{tool}")
    monkeypatch.setattr(sys, "argv", [f"mjswarm-{tool}", *args])
    try:
        return mod.main(args) if tool in ("train", "eval", "scene", "render") else mod.main()
    except SystemExit as exc:  # argparse usage errors
        return int(exc.code or 0)


T = ["--set", *TINY_WORLD, "train.device=cpu"]
BAD = [
    # (tool, args with {names} of fixture files, what the line must say)
    ("train", ["--config", "{bad_yaml}"], "not valid YAML"),
    ("train", ["--config", "configs/default.yaml", "--set", "env.num_agents=[1"], "not valid YAML"),
    ("train", ["--config", "{cycle_a}"], "cycle"),
    ("train", ["--config", "{binary}"], "not UTF-8"),
    ("train", ["--config", "{dir}"], "is a directory"),
    ("train", ["--config", "{dup_keys}"], "duplicate key 'num_agents'"),
    ("train", ["--config", "{env_scalar}", "--set", "env.num_agents=3"], "env: expected a mapping"),
    ("train", ["--config", "configs/default.yaml", "--out", "{a_file}/run", *T], "cannot write"),
    ("train", ["--config", "configs/default.yaml", *T, "env.max_action=1.0e+308"], "env.max_action"),
    ("inspect", ["--set", "env.collision_radius=1.0e-9", "--steps", "1", "--json", "{dir}/c.json"],
     "env.collision_radius: must be >= 2 * env.rover_radius = 2.1"),
    ("train", ["--config", "configs/default.yaml", *T, "env.mujoco.guidance_period=.inf"], "guidance_period"),
    ("train", ["--config", "configs/default.yaml", *T, "env.layout.num_targets=2000000"], "env.layout.num_targets"),
    ("train", ["--config", "configs/default.yaml", *T, "env.grid_cells=[100000,100000]"], "env.grid_cells"),
    ("train", ["--config", "configs/default.yaml", *T, "env.lidar_range=.inf"], "env.lidar_range"),
    ("train", ["--config", "configs/default.yaml", *T, "env.lidar_noise=.inf"], "env.lidar_noise"),
    ("train", ["--config", "configs/default.yaml", *T, "env.mixed_weight=.inf"], "env.mixed_weight"),
    ("train", ["--config", "configs/default.yaml", *T, "env.mujoco.rover_mass=1.0e-6"], "env.mujoco.rover_mass"),
    ("train", ["--config", "configs/default.yaml", *T, "env.scenario=mapping"],
     "env.scenario: 'mapping' is not one of ['exploration', 'coverage']"),
    ("train", ["--config", "configs/default.yaml", *T, "env.backend=mujoco", "env.mujoco.world=mars"],
     "env.mujoco.world: 'mars' is not one of ['flat', 'terrain']"),
    ("train", ["--config", "configs/default.yaml", *T, "env.backend=mujoco", "env.mujoco.world=terrain",
               "env.layout.map_size=[1000,1000]", "env.mujoco.terrain.resolution=0.1"],
     "env.mujoco.terrain.resolution: 0.1 m over a 1000 x 1000 m map"),
    ("train", ["--config", "configs/default.yaml", *T, "env.scenarios.coverage.footprint=3"],
     "did you mean 'env.scenarios.coverage.footprint_radius'"),
    ("train", ["--config", "configs/default.yaml", *T, "env.scenario=coverage", "env.scenarios.coverage.cell=0.01",
               "env.scenarios.coverage.footprint_radius=1"], "env.scenarios.coverage.cell: 0.01 m gives 4000 x 4000"),
    ("train", ["--config", "configs/default.yaml", *T, "env.layout.file={binary}"], "env.layout.file"),
    ("train", ["--config", "configs/default.yaml", *T, "env.layout.mode=fixed", "env.layout.file={binary}"],
     "not a layout JSON"),
    ("train", ["--resume", "{counters_list}"], "'counters' must be a dict"),
    ("train", ["--resume", "{learner_none}"], "'learner' must be a dict"),
    ("train", ["--resume", "{config_bad_yaml}"], "not valid YAML"),
    ("train", ["--resume", "{pickled}"], "refused"),
    ("train", ["--resume", "{dir}/nothing"], "not a run directory"),
    ("inspect", ["--policy", "{garbage_pt}", "--json", "{dir}/i.json"], "corrupt"),
    ("inspect", ["--json", "{a_file}/i.json"], "--json"),
    ("inspect", ["--seed", "-1", "--json", "{dir}/i.json"], "--seed"),
    ("inspect", ["--set", "env.backend=mujoco", "env.mujoco.rover_file={broken_rover}", "--json", "{dir}/i.json"],
     "broken_rover is not valid MJCF"),
    ("inspect", ["--config", "{bad_yaml}", "--json", "{dir}/i.json"], "not valid YAML"),
    ("eval", ["{good_pt}", "--json", "{a_file}/e.json"], "--json"),
    ("eval", ["{good_pt}", "--trace", "{a_file}/t.png"], "--trace"),
    ("eval", ["{good_pt}", "--mcap", "{a_file}/e.mcap"], "--mcap"),
    ("eval", ["{good_pt}", "--seed", "-1"], "--seed"),
    ("eval", ["{garbage_pt}"], "corrupt"),
    ("scene", ["--out", "{a_file}/s.xml"], "--out"),
    ("scene", ["--seed", "-1", "--out", "{dir}/s.xml"], "--seed"),
    ("render", ["--policy", "random", "--out", "{dir}/v.mp4", "--fps", "-1"], "--fps"),
    ("render", ["--policy", "random", "--out", "{dir}/v.mp4", "--fps", "0"], "--fps"),
    ("render", ["--policy", "random", "--out", "{dir}/v.mp4", "--steps", "-1"], "--steps"),
    ("render", ["--policy", "random", "--out", "{dir}/v.mp4", "--trail", "-5"], "--trail"),
    ("ablate", ["{empty_grid}", "--dry-run"], "empty"),
    ("ablate", ["{nameless_grid}", "--dry-run"], "'name'"),
    ("ablate", ["{eval_axis_train_key}", "--dry-run"], "no effect on an eval-stage axis"),
    ("ablate", ["configs/ablations/fidelity.yaml", "--threads", "0"], "--threads"),
]
if not torch.cuda.is_available():
    BAD.append(("train", ["--config", "configs/default.yaml", *T, "--device", "cuda"], "no CUDA device"))


@pytest.mark.parametrize("tool, args, says", BAD, ids=[f"{t}-{i}" for i, (t, _, _) in enumerate(BAD)])
def test_bad_input_is_one_clear_line(tool, args, says, files, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    args = [a.format(**{k: str(v) for k, v in files.items()}) for a in args]
    rc = call(tool, args, monkeypatch)
    err = capsys.readouterr().err
    lines = [line for line in err.strip().splitlines() if not line.startswith("run directory:")]
    assert rc != 0, err
    assert "Traceback" not in err
    assert len(lines) == 1, err
    assert says in lines[0], err
    assert "weights_only=False" not in err


GOOD = [
    ("inspect", ["--set", "env.collision_radius=2.1000001", "--steps", "1", "--json", "{dir}/hang.json"]),
    ("inspect", ["--set", "env.lidar_range=1e2", "env.mujoco.timestep=1e-3", "--steps", "1",
                 "--json", "{dir}/sci.json"]),
    ("inspect", ["--set", "env.num_agents=1", "--set", "env.layout.num_targets=0", "--steps", "2",
                 "--json", "{dir}/edge.json"]),
    ("scene", ["--set", "env.mujoco.timestep=0.05", "--out", "{dir}/sub/scene.xml"]),
    ("scene", ["--set", "env.backend=mujoco", "env.mujoco.world=terrain", "--out", "{dir}/terrain.xml"]),
    ("train", ["--config", "configs/default.yaml", "--out", "{dir}/tiny", "--set", *TINY_RUN,
               "--set", "train.total_samples=120", "train.progress=false", "train.tensorboard=false"]),
]


@pytest.mark.parametrize("tool, args", GOOD, ids=[f"{t}-{i}" for i, (t, _) in enumerate(GOOD)])
def test_valid_edge_cases_run(tool, args, files, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    args = [a.format(**{k: str(v) for k, v in files.items()}) for a in args]
    assert call(tool, args, monkeypatch) == 0, capsys.readouterr().err
