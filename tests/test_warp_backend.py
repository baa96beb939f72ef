"""The MuJoCo Warp backend (CPU Warp device) against the mujoco backend on the same layouts and actions."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco_warp")

from mjswarm.config import load_config  # noqa: E402
from mjswarm.envs import make_env  # noqa: E402

SETS = ["env.num_envs=4", "env.occupancy_grid=false", "algo.name=ippo", "env.occupancy=raster"]


@pytest.mark.slow
@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_warp_reproduces_the_mujoco_backend(rover: str) -> None:
    sets = [*SETS, "env.occupancy=raster"] if rover == "diffdrive" else SETS
    mujoco_env = make_env(load_config(f"configs/mujoco/{rover}.yaml", sets).env)
    warp_env = make_env(load_config(f"configs/mujoco/{rover}.yaml", [*sets, "env.backend=warp"]).env)
    om, ow = mujoco_env.reset(3), warp_env.reset(3)
    np.testing.assert_array_equal(mujoco_env.positions, warp_env.positions)
    np.testing.assert_allclose(om.lidar, ow.lidar, atol=0.01)
    rng = np.random.default_rng(0)
    for _ in range(3):
        actions = rng.uniform(-1, 1, (4, 7, 2))
        rm, rw = mujoco_env.step(actions), warp_env.step(actions)
        np.testing.assert_allclose(warp_env.positions, mujoco_env.positions, atol=0.05)
        if rover == "slide":
            np.testing.assert_allclose(rw.obs.lidar, rm.obs.lidar, atol=0.01)
        else:
            # diffdrive poses part by 1-4 cm over a 1.5 s guidance step (float32 physics, Warp's own colliders;
            # Warp's CPU code is compiled for the host's instruction set, so the digits differ between machines),
            # enough for a beam that grazes a rover's, marker's or rock's edge to hit on one backend only: 0-3
            # of the 3,024 beams per step on the machines measured, so the bound is 0.5% of them
            off = np.abs(rw.obs.lidar - rm.obs.lidar) > 0.01
            assert off.mean() <= 0.005, f"{off.sum()} of {off.size} beams differ by more than 0.01"
        np.testing.assert_array_equal(rw.info["found"], rm.info["found"])
        np.testing.assert_array_equal(warp_env.targets_alive, mujoco_env.targets_alive)


@pytest.mark.slow
def test_the_gpu_check_benchmark_runs_on_the_cpu(tmp_path: Path) -> None:
    out = tmp_path / "warp.json"
    root = Path(__file__).resolve().parents[1]
    subprocess.run([sys.executable, "scripts/bench_warp.py", "--sizes", "2", "--eager-sizes", "2",
                    "--terrain-sizes", "3", "--steps", "1", "--learner-samples", "0", "--out", str(out)],
                   cwd=root, check=True, timeout=600)
    data = json.loads(out.read_text())
    assert data["device"].startswith("cpu") and data["peak_gpu_memory_mib"] is None
    assert [(r["world"], r["num_envs"], r["graph_capture"]) for r in data["rows"]] == [
        ("flat", 2, True), ("flat", 2, False), ("terrain", 3, True)]
    assert all(r["guidance_steps_per_s"] > r["guidance_steps_per_s_with_resets"] > 0 and r["reset_s"] > 0
               for r in data["rows"])


@pytest.mark.slow
def test_rover_contacts_come_from_the_physics_as_on_the_mujoco_backend() -> None:
    """Two rovers driven into each other, three pressed together, one alone: the same flags and pair counts
    on both backends; a pair that brushes past and ends apart is flagged (the centre-distance rule would not)."""
    from helpers import make_layout

    sets = ["env.num_envs=3", "env.num_agents=4", "env.occupancy_grid=false", "algo.name=ippo",
            "env.occupancy=raster"]
    envs = [make_env(load_config("configs/mujoco/slide.yaml", [*sets, f"env.backend={b}"]).env)
            for b in ("mujoco", "warp")]
    far = [[95.0, 5.0]]
    layouts = [make_layout([[48.0, 50.0], [52.0, 50.0], [20.0, 20.0], [80.0, 80.0]], targets=far),
               make_layout([[47.5, 50.0], [52.5, 50.0], [50.0, 54.0], [20.0, 80.0]], targets=far),
               make_layout([[49.0, 50.0], [50.0, 52.0], [20.0, 20.0], [80.0, 80.0]], targets=far)]
    actions = np.zeros((3, 4, 2))
    actions[0, 0], actions[0, 1] = [2.0, 0.0], [-2.0, 0.0]  # head on
    actions[1, 0], actions[1, 1], actions[1, 2] = [1.5, 1.0], [-1.5, 1.0], [0.0, -2.0]  # three into one spot
    actions[2, 0] = [2.0, 0.0]  # brushes past rover 1 (2 m apart across, shells 2.1 m wide) and ends 2.2 m from it
    results = []
    for env in envs:
        for i, layout in enumerate(layouts):
            env.set_layout(i, layout)
        results.append(env.step(actions))
    for key in ("collided", "agent_collisions"):
        np.testing.assert_array_equal(results[1].info[key], results[0].info[key], err_msg=key)
    assert results[1].info["collided"][0].tolist() == [True, True, False, False]
    assert results[1].info["collided"][1, :3].all() and results[1].info["agent_collisions"][1] >= 2
    assert results[1].info["collided"][2].tolist() == [True, True, False, False]
    assert np.linalg.norm(np.diff(envs[1].positions[2, :2], axis=0)) > envs[1].cfg.collision_radius
    for env in envs:
        env.close()


@pytest.mark.slow
def test_the_backend_comparison_script_runs(tmp_path: Path, monkeypatch) -> None:
    """scripts/warp_vs_mujoco.py on a tiny budget: both backends' records, the summary and its table; a rung not run
    keeps its entry of the summary already there (same policy, episodes and seed), with its command."""
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "scripts"))
    import warp_vs_mujoco

    scores = {"wall_s": 1.0, **{m: {"mean": 1.0, "ci95_half_width": 0.5} for m in warp_vs_mujoco.METRICS}}
    earlier = {"mujoco": scores, "warp": scores, "targets_warp_minus_mujoco": {"mean": 0.0, "ci95_half_width": 0.5}}
    (tmp_path / "summary.json").write_text(json.dumps({
        "policy": "results/warp/policies/thesis_rich_ippo_s0.pt", "episodes": 2, "seed": 20261222,
        "command": "an earlier run", "rovers": {"terrain": earlier, "slide": earlier}}))
    assert warp_vs_mujoco.main(["--out", str(tmp_path), "--episodes", "2", "--steps", "3", "--rovers", "slide"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    slide = summary["rovers"]["slide"]
    assert set(slide) == {"mujoco", "warp", "targets_warp_minus_mujoco", "command"} and slide["warp"]["wall_s"] > 0
    assert slide["command"].endswith("--rovers slide")
    assert summary["rovers"]["terrain"] == {**earlier, "command": "an earlier run"}
    records = json.loads((tmp_path / "runs" / "slide_warp.json").read_text())["records"]
    assert len(records) == 2 and all(r["length"] == 3 for r in records)
    table = (tmp_path / "table.md").read_text()
    assert "| slide | targets_explored |" in table and "| terrain | targets_explored | 1.0 +- 0.5 |" in table


@pytest.mark.slow
@pytest.mark.parametrize("rover,scenario,max_steps,steps,resume_at", [
    ("slide", "exploration", 12, 30, 20), ("diffdrive", "exploration", 4, 10, 6), ("slide", "coverage", 5, 12, 7),
    ("terrain", "exploration", 5, 12, 7)])  # terrain: each world on its own heightfield, new ones at each episode
def test_the_device_resident_state_steps_as_the_host_state(rover: str, scenario: str, max_steps: int, steps: int,
                                                           resume_at: int) -> None:
    """env.device=cpu keeps the core's state in torch tensors beside the Warp worlds (the diffdrive controller's
    commands computed there too): over episodes that collect targets or sweep ground, hit rocks and end
    (autoreset), observations, rewards, flags and episode records are the host state's value for value, as
    tensors; a checkpoint of it resumes on the device and steps on the same."""
    import torch

    sets = ["env.num_envs=3", "env.num_agents=4", "env.layout.num_targets=120", "env.backend=warp",
            f"env.max_steps={max_steps}", "env.occupancy=raster", f"env.scenario={scenario}"]
    config = f"configs/mujoco/{rover}.yaml"
    host = make_env(load_config(config, sets).env)
    device = make_env(load_config(config, [*sets, "env.device=cpu"]).env)
    assert isinstance(device.reset(2).lidar, torch.Tensor)
    host.reset(2)
    plan = np.random.default_rng(0).uniform(-2, 2, (steps, 3, 4, 2))
    ended, found, after = 0, 0, []
    for step, actions in enumerate(plan):
        rh, rd = host.step(actions), device.step(torch.from_numpy(actions))
        for name in ("lidar", "positions", "grid", "features", "elapsed"):
            value = getattr(rd.obs, name)
            assert isinstance(value, torch.Tensor), name
            np.testing.assert_array_equal(value.numpy(), getattr(rh.obs, name), err_msg=f"step {step}: {name}")
        np.testing.assert_array_equal(rd.rewards.numpy(), rh.rewards)
        for key in ("found", "collided", "agent_collisions", "obstacle_collisions"):
            np.testing.assert_array_equal(rd.info[key].numpy(), rh.info[key], err_msg=key)
        np.testing.assert_array_equal(rd.terminated.numpy(), rh.terminated)
        np.testing.assert_array_equal(rd.truncated.numpy(), rh.truncated)
        if rh.info["episode"] is not None:
            ended += 1
            for key, value in rh.info["episode"].items():
                np.testing.assert_array_equal(rd.info["episode"][key].numpy(), value, err_msg=key)
        found += int(rh.info["found"].sum())
        if step == resume_at:
            saved = device.state_dict()
        if step > resume_at:
            after.append(rd)
    assert ended == 2 and (found > 0 or rover != "slide")
    resumed = make_env(load_config(config, [*sets, "env.device=cpu"]).env)
    resumed.load_state_dict(saved)
    for actions, expected in zip(plan[resume_at + 1:], after, strict=True):  # across the second episode's end
        got = resumed.step(torch.from_numpy(actions))
        torch.testing.assert_close(got.obs.lidar, expected.obs.lidar, rtol=0, atol=0)
        torch.testing.assert_close(got.rewards, expected.rewards, rtol=0, atol=0)


def test_a_device_resident_state_needs_the_warp_backend() -> None:
    from mjswarm.config import ConfigError

    with pytest.raises(ConfigError, match="env.backend: a device-resident state needs env.backend=warp"):
        load_config("configs/mujoco/slide.yaml", ["env.device=cpu"])
    with pytest.raises(ConfigError, match="env.device: must be 'host' or a torch device"):
        load_config("configs/mujoco/slide.yaml", ["env.backend=warp", "env.occupancy=raster", "env.device=gpu"])


@pytest.mark.slow
def test_the_learner_collects_and_updates_on_the_device_state() -> None:
    """With env.device the rollout buffer, actions and advantages stay tensors beside the environment, and one
    collect + update moves the networks as the host state's run does (to float32 rounding: the advantages'
    mean and spread are reduced in another order)."""
    import torch

    from mjswarm.learn.ppo import PPO

    sets = ["env.num_envs=3", "env.num_agents=4", "env.layout.num_targets=60", "env.backend=warp",
            "env.occupancy=raster", "train.device=cpu"]
    nets = {}
    for device in ("host", "cpu"):
        cfg = load_config("configs/mujoco/slide.yaml", [*sets, f"env.device={device}"])
        env = make_env(cfg.env)
        learner = PPO(cfg.algo, cfg.env, "cpu", seed=1)
        buf, _, _ = learner.collect(env, env.reset(4), 6)
        assert isinstance(buf.own, torch.Tensor if device == "cpu" else np.ndarray)
        assert isinstance(buf.actions, torch.Tensor if device == "cpu" else np.ndarray)
        stats = learner.update(buf)
        assert np.isfinite(stats["critic_loss"])
        critic = {f"critic.{k}": v for k, v in learner.critic.state_dict().items()}
        nets[device] = {**learner.actor.state_dict(), **critic}
        env.close()
    for key, value in nets["host"].items():
        torch.testing.assert_close(nets["cpu"][key], value, rtol=0, atol=1e-5, msg=key)


@pytest.mark.slow
def test_mujoco_warp_gives_each_world_its_own_heightfield() -> None:
    """The fact a terrain world on warp would rest on: MuJoCo Warp keeps one pool of elevation data but batches
    each geom's heightfield id per world (``geom_dataid``), so worlds of one model can stand on different ground:
    a ball settles on its own world's heightfield, 1 m higher where that ground is 1 m higher."""
    import mujoco

    from mjswarm.envs.warp_env import _warp

    wp, mjw = _warp()
    spec = mujoco.MjSpec()
    for k in range(2):
        spec.add_hfield(name=f"ground{k}", nrow=5, ncol=5, size=[5, 5, 1, 0.1], userdata=[0.0] * 25)
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="ground0")
    ball = spec.worldbody.add_body(name="ball", pos=[0, 0, 2])
    ball.add_freejoint()
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.2, 0, 0])
    mjm = spec.compile()
    mjm.hfield_data[25:] = 1.0  # the second heightfield: 1 m (its elevation range) everywhere
    model = mjw.put_model(mjm)
    dataid = np.tile(mjm.geom_dataid, (2, 1))
    dataid[1, 0] = 1  # world 1's ground is the second heightfield
    model.geom_dataid = wp.array(dataid, dtype=int)
    data = mjw.make_data(mjm, nworld=2, nconmax=16, njmax=64)
    for _ in range(600):
        mjw.step(model, data)
    np.testing.assert_allclose(data.qpos.numpy()[:, 2], [0.2, 1.2], atol=0.01)


def test_every_run_of_the_gpu_check_is_a_valid_config() -> None:
    """What scripts/gpu_check.sh asks of bench_warp.py validates before a device is spent on it: every batch size
    of every world, with and without graph capture, and the learner's run (and the CPU test's few worlds)."""
    import re
    import shlex

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "scripts"))
    try:
        import bench_warp
    finally:
        sys.path.pop(0)
    line = re.search(r"bench_warp\.py (.*?)\"\$@\"", (root / "scripts/gpu_check.sh").read_text(), re.S).group(1)
    args = bench_warp.parser().parse_args(shlex.split(line.replace("\\\n", " ")))
    assert args.sizes == [256, 1024, 4096, 8192]
    runs = [("flat", e, True) for e in [1, 2, 3, *args.sizes]] + [("flat", e, False) for e in args.eager_sizes]
    for world, e, capture in runs + [("terrain", e, True) for e in args.terrain_sizes]:
        cfg = load_config(bench_warp.PRESETS[world], bench_warp.warp_sets(e, "cuda", capture))
        assert (cfg.env.num_envs, cfg.env.mujoco.graph_capture) == (e, capture)
    load_config(bench_warp.LEARNER_CONFIG, bench_warp.learner_sets(args.learner_samples, args.learner_envs, "cuda"))


@pytest.mark.slow
@pytest.mark.parametrize("config", ["slide", "diffdrive", "terrain"])
def test_the_bvh_lidar_reads_what_the_brute_force_cast_does(config: str) -> None:
    """The LIDAR cast through MuJoCo Warp's bounding-volume hierarchy (refit before each scan) gives the distances
    the cast over every geom gives, bit for bit: after steps that move rovers and collect targets, and after new
    layouts (rocks resized and moved, markers parked); on terrain in the ground-relative LIDAR's flat mirror."""
    env = make_env(load_config(f"configs/mujoco/{config}.yaml",
                               ["env.num_envs=3", "env.backend=warp", "env.occupancy=raster"]).env)
    assert env._bvh is not None
    rng = np.random.default_rng(1)
    for seed in (3, 4):
        env.reset(seed)
        for _ in range(2):
            env.step(rng.uniform(-2, 2, (3, env.num_agents, 2)))
        bvh = env._bvh
        fast = env._scan_lidar()
        env._bvh = None
        brute = env._scan_lidar()
        env._bvh = bvh
        np.testing.assert_array_equal(fast, brute)
        assert np.isfinite(brute).any(axis=(0, 1, 3)).all()  # every channel hit something
    assert not env.targets_alive.all()
    env.close()
