"""MuJoCo backend physics: setpoint control, rock contacts, both rover models, health resets, workers."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from helpers import make_layout

from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.mujoco.controller import make_controller
from mjswarm.envs.mujoco.guidance import guide_worlds

FAR = [[95.0, 5.0]]  # one target out of the way, so an episode does not end for want of targets


def mujoco_config(rover: str = "slide", num_envs: int = 1, num_agents: int = 2, **mj) -> EnvConfig:
    cfg = EnvConfig(backend="mujoco", num_envs=num_envs, num_agents=num_agents, occupancy="raster")
    cfg.layout.num_targets = 20
    cfg.layout.num_obstacles = 4
    cfg.layout.num_center_obstacles = 1
    cfg.mujoco.rover = rover
    for key, value in mj.items():
        setattr(cfg.mujoco, key, value)
    return cfg


def test_free_space_step_reaches_setpoint():
    env = make_env(mujoco_config())
    try:
        env.set_layout(0, make_layout([[30, 30], [70, 70]], targets=FAR))
        action = np.array([[[2.0, -2.0], [-1.5, 0.7]]])
        r = env.step(action)
        setpoint = np.array([[32.0, 28.0], [68.5, 70.7]])
        assert np.linalg.norm(r.obs.positions[0] - setpoint, axis=1).max() < 0.2
        assert not r.info["collided"].any()
    finally:
        env.close()


def test_rover_driven_into_rock_stops_and_is_flagged():
    env = make_env(mujoco_config())
    try:
        rock = [40.0, 45.0, 45.0, 55.0]  # west face at x = 40
        env.set_layout(0, make_layout([[37.5, 50.0], [70, 70]], targets=FAR, obstacles=[rock]))
        flagged = []
        for _ in range(4):
            r = env.step(np.array([[[2.0, 0.0], [0.0, 0.0]]]))
            flagged.append(bool(r.info["collided"][0, 0]))
        x = r.obs.positions[0, 0, 0]
        gap = rock[0] - x - env.cfg.rover_radius
        assert gap > -0.03, f"rover penetrates the rock by {-gap:.3f} m"
        assert gap < 0.05, "rover should rest against the rock"
        assert all(flagged[1:]) and r.info["obstacle_collisions"][0] == 1
        assert not r.info["collided"][0, 1]
    finally:
        env.close()


def test_rovers_collide_physically_and_are_flagged():
    env = make_env(mujoco_config())
    try:
        env.set_layout(0, make_layout([[48.0, 50.0], [52.0, 50.0]], targets=FAR))
        r = env.step(np.array([[[2.0, 0.0], [-2.0, 0.0]]]))
        assert r.info["agent_collisions"][0] == 1 and r.info["collided"][0].all()
        gap = np.linalg.norm(r.obs.positions[0, 0] - r.obs.positions[0, 1])
        assert gap > 2 * env.cfg.rover_radius - 0.05  # they push, they do not pass through
    finally:
        env.close()


@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_rover_models_run_an_episode(rover):
    cfg = mujoco_config(rover, num_agents=3)
    cfg.max_steps = 6
    if rover == "diffdrive":
        cfg.mujoco.guidance_period = 1.5
    env = make_env(cfg)
    try:
        obs = env.reset(seed=0)
        start = obs.positions.copy()
        heading = np.array([1.0, 0.5])
        done = False
        for _ in range(cfg.max_steps):
            r = env.step(np.broadcast_to(heading, (1, 3, 2)).copy())
            assert np.isfinite(r.obs.lidar).all() and not r.info["physics_reset"].any()
            done = bool(r.done[0])
            moved = r.info["final_obs"].positions if done else r.obs.positions
        assert done and r.info["episode"]["length"][0] == cfg.max_steps
        travel = np.linalg.norm(moved - start, axis=-1)
        assert (travel > 3.0).all(), f"{rover} rovers barely moved: {travel}"
    finally:
        env.close()


def test_diffdrive_reaches_a_2m_setpoint():
    cfg = mujoco_config("diffdrive", guidance_period=1.5)
    env = make_env(cfg)
    try:
        env.set_layout(0, make_layout([[30, 30], [70, 70]], targets=FAR))
        r = env.step(np.array([[[2.0, 0.0], [0.0, -2.0]]]))
        setpoint = np.array([[32.0, 30.0], [70.0, 68.0]])
        assert np.linalg.norm(r.obs.positions[0] - setpoint, axis=1).max() < 0.3
    finally:
        env.close()


def test_nan_state_resets_the_environment_and_is_counted():
    env = make_env(mujoco_config(num_envs=2))
    try:
        env.reset(seed=0)
        start = env.positions.copy()
        env.worlds[1].data.qvel[0] = np.nan  # diverged physics in env 1 only
        r = env.step(np.zeros((2, 2, 2)))
        assert r.info["physics_reset"].tolist() == [False, True]
        assert r.truncated[1] and not r.truncated[0]
        assert r.info["episode"]["physics_resets"][1] == 1
        assert "BADQVEL" in env.last_unstable_reasons[1] or "non-finite" in env.last_unstable_reasons[1]
        assert np.isfinite(r.obs.positions).all()
        np.testing.assert_allclose(r.obs.positions[1], start[1], atol=1e-6)  # fresh episode, same fixed layout
        r = env.step(np.zeros((2, 2, 2)))
        assert not r.info["physics_reset"].any()
    finally:
        env.close()


def test_runaway_velocity_resets_the_environment():
    env = make_env(mujoco_config())
    try:
        env.reset(seed=0)
        world = env.worlds[0]
        world.data.qvel[0] = 1e4  # a huge kick: faster than env.mujoco.runaway_speed
        r = env.step(np.zeros((1, 2, 2)))
        assert r.info["physics_reset"][0] and r.info["episode"]["physics_resets"][0] == 1
    finally:
        env.close()


@pytest.mark.parametrize("rover, lidar", [("slide", None), ("diffdrive", None), ("slide", "mast_plane"),
                                          ("diffdrive", "ground_relative")])
def test_worker_threads_match_serial_stepping(rover, lidar):
    """Physics threads (the native loops of physics chunks and casts shared out world by world) step the batch
    bit for bit as one thread does, on flat ground and on terrain with either LIDAR rule (lidar): positions,
    LIDAR, rewards, targets found and collisions."""
    results = []
    for workers in (1, 2):
        cfg = mujoco_config(rover, num_envs=3, num_agents=3, workers=workers)
        if lidar is not None:
            cfg.mujoco.world = "terrain"
            cfg.mujoco.terrain.lidar = lidar
        env = make_env(cfg)
        try:
            env.reset(seed=4)
            rng = np.random.default_rng(0)
            steps = []
            for _ in range(6):
                r = env.step(rng.uniform(-2, 2, (3, 3, 2)))
                steps.append((r.obs.positions.copy(), r.obs.lidar.copy(), r.rewards.copy(), r.info["found"].copy(),
                              r.info["collided"].copy()))
            results.append(steps)
        finally:
            env.close()
    for serial, threaded in zip(*results, strict=True):
        for a, b in zip(serial, threaded, strict=True):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("rover", ["slide", "diffdrive"])
def test_a_batch_of_different_layouts_steps_as_each_world_alone(rover):
    """One guidance step of worlds with different layouts (each its own model, rover homes and starts) gives each
    world what ``World.guide`` gives it alone: positions, flags and end state, bit for bit."""
    cfg = mujoco_config(rover, num_envs=3, num_agents=3)
    cfg.layout.mode = "rich"
    env = make_env(cfg)
    try:
        env.reset(seed=7)
        assert len({w.model._address for w in env.worlds}) == 3
        assert not np.array_equal(env.worlds[0].index.rovers.home, env.worlds[1].index.rovers.home)
        setpoints = env.positions + np.random.default_rng(1).uniform(-2, 2, env.positions.shape)
        start = [w.get_state() for w in env.worlds]
        batch = guide_worlds(env.worlds, setpoints)
        end = [(w.data.qpos.copy(), w.data.qvel.copy()) for w in env.worlds]
        for i, world in enumerate(env.worlds):
            world.set_state(start[i])
            alone = world.guide(setpoints[i])
            np.testing.assert_array_equal(alone.positions, batch.positions[i])
            np.testing.assert_array_equal(alone.obstacle_contact, batch.obstacle_contact[i])
            np.testing.assert_array_equal(world.data.qpos, end[i][0])
            np.testing.assert_array_equal(world.data.qvel, end[i][1])
        before = np.linalg.norm(env.positions - setpoints, axis=-1).mean(axis=1)
        assert (np.linalg.norm(batch.positions - setpoints, axis=-1).mean(axis=1) < before).all()  # its own goals
    finally:
        env.close()


def test_a_scan_begun_after_guidance_is_cast_again_if_the_rovers_moved():
    """With physics threads the guidance step begins the rover and obstacle channels' casts for the core's
    positions; the scan finishes them, unless the positions changed in between: then it casts everything anew."""
    env = make_env(mujoco_config("slide", num_envs=3, num_agents=3, workers=2))
    try:
        env.reset(seed=4)
        env.step(np.full((3, 3, 2), 1.0))
        outcome = env._apply_guidance(np.full((3, 3, 2), 1.0))
        assert env._early_scan is not None
        env.positions = outcome.positions  # the core's step, none unstable
        begun = env._scan_lidar()
        assert env._early_scan is None
        np.testing.assert_array_equal(begun, env._start_scan(env.positions).finish())
        env._apply_guidance(np.zeros((3, 3, 2)))
        env.positions = env.positions + 0.5  # moved after the casts began
        moved = env._scan_lidar()
        np.testing.assert_array_equal(moved, env._start_scan(env.positions).finish())
        assert not np.array_equal(moved, begun)
    finally:
        env.close()


def test_tipped_over_rover_resets_the_environment():
    env = make_env(mujoco_config("diffdrive"))
    try:
        env.reset(seed=0)
        world = env.worlds[0]
        q = world.index.rovers.qpos[0]
        world.data.qpos[q + 2] = 1.5
        world.data.qpos[q + 3:q + 7] = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0)  # on its side
        r = env.step(np.zeros((1, 2, 2)))
        assert r.info["physics_reset"][0] and "tipped" in env.last_unstable_reasons[0]
    finally:
        env.close()


@pytest.mark.parametrize("rover,control_period", [("slide", 0.02), ("diffdrive", 0.02), ("diffdrive", 0.03)])
def test_guidance_rollout_matches_a_plain_mj_step_loop(rover, control_period):
    """The rollout-based guidance step is mj_step bit for bit, and its contact sensors flag what
    the contact list shows (0.03 s control periods leave a shorter last chunk of 4 steps)."""
    cfg = mujoco_config(rover, num_agents=4, control_period=control_period)
    env = make_env(cfg)
    try:
        # Two pairs side by side and a rock next to the first: pushes create every kind of contact.
        rock = [40.0, 45.0, 45.0, 55.0]
        env.set_layout(0, make_layout([[37.5, 50.0], [35.0, 50.0], [60.0, 50.0], [62.5, 50.0]],
                                      targets=FAR, obstacles=[rock]))
        world = env.worlds[0]
        m, index = world.model, world.index
        twin = mujoco.MjData(m)
        mujoco.mj_copyData(twin, m, world.data)
        twin_ctl = make_controller(m, index.rovers, cfg.mujoco)
        owner = np.full(m.ngeom, -1)
        owner[index.rovers.shells] = np.arange(4)
        obstacle = np.zeros(m.ngeom, dtype=bool)
        obstacle[np.r_[index.rocks, index.walls]] = True
        rng = np.random.default_rng(1)
        flags_seen = np.zeros(2, dtype=bool)
        push = np.array([[2.0, 0.0], [2.0, 0.0], [0.0, 0.0], [-2.0, 0.0]])  # into the rock, into each other
        for step in range(4):
            setpoints = world.positions() + (push if step < 2 else rng.uniform(-2, 2, (4, 2)))
            report = world.guide(setpoints)
            twin_ctl.set_goal(twin, setpoints)
            hit, touch = np.zeros(4, dtype=bool), set()
            for k in range(cfg.mujoco.substeps):
                mujoco.mj_step(m, twin)
                for g1, g2 in twin.contact.geom[: twin.ncon]:
                    a, b = owner[g1], owner[g2]
                    if a >= 0 and b >= 0:
                        touch.add((min(a, b), max(a, b)))
                    elif a >= 0 and obstacle[g2]:
                        hit[a] = True
                    elif b >= 0 and obstacle[g1]:
                        hit[b] = True
                if twin_ctl.needs_updates and (k + 1) % cfg.mujoco.control_substeps == 0:
                    twin_ctl.update(twin)
            mujoco.mj_kinematics(m, twin)  # as the guidance step does: the next goal sees the end state
            np.testing.assert_array_equal(world.data.qpos, twin.qpos)
            np.testing.assert_array_equal(report.obstacle_contact, hit)
            assert report.agent_pairs == len(touch)
            np.testing.assert_array_equal(np.flatnonzero(report.agent_contact), sorted({i for p in touch for i in p}))
            flags_seen |= [hit.any(), bool(touch)]
        assert flags_seen.all(), "the scene should produce rock and rover contacts"
    finally:
        env.close()


@pytest.mark.parametrize("rover,scenario", [("slide", "free"), ("slide", "rock"), ("diffdrive", "free")])
def test_default_timesteps_track_a_fine_reference(rover, scenario):
    """Each rover's default timestep ends guidance steps near a 0.0005 s simulation: the slide
    rover three steps within 3 cm (free moves; pushing into a rock; its servo lags ~6 cm after
    0.5 s), the diffdrive rover its first 1.5 s move within 6 cm (later moves diverge at any
    timestep: its heading decisions amplify small differences)."""
    if scenario == "free":
        layout = make_layout([[30.0, 50.0], [60.0, 60.0]], targets=FAR)
        actions = np.array([[[2.0, 0.0], [1.5, -1.0]], [[1.0, 1.0], [-2.0, 0.5]], [[0.0, -2.0], [0.5, 0.5]]])
    else:
        layout = make_layout([[37.5, 50.0], [60.0, 60.0]], targets=FAR, obstacles=[[40.0, 45.0, 45.0, 55.0]])
        actions = np.array([[[2.0, 0.0], [0.0, 0.0]], [[2.0, 0.0], [0.0, 0.0]], [[2.0, 0.5], [0.0, 0.0]]])
    if rover == "diffdrive":
        actions, period, tolerance = actions[:1], 1.5, 0.06
    else:
        period, tolerance = 0.5, 0.03
    ends = {}
    for timestep in (None, 0.0005):
        env = make_env(mujoco_config(rover, timestep=timestep, guidance_period=period))
        try:
            env.set_layout(0, layout)
            ends[timestep] = np.array([env.step(a[None]).obs.positions[0].copy() for a in actions])
        finally:
            env.close()
    gap = np.linalg.norm(ends[None] - ends[0.0005], axis=-1).max()
    assert gap < tolerance, f"{rover} at its default timestep ends {gap:.3f} m from the 0.0005 s reference"


def test_timestep_defaults_follow_the_rover():
    cfg = mujoco_config("slide")
    assert cfg.mujoco.physics_timestep == 0.01 and cfg.mujoco.substeps == 50
    cfg = mujoco_config("diffdrive")  # issue #13: 0.01 s (was 0.002 s) and a 0.1 s control period (was 0.02 s)
    assert cfg.mujoco.physics_timestep == 0.01 and cfg.mujoco.control_substeps == 10
    cfg = mujoco_config("slide", timestep=0.002)
    assert cfg.mujoco.substeps == 250
    env = make_env(mujoco_config("diffdrive"))
    try:
        env.reset(seed=0)
        assert env.worlds[0].model.opt.timestep == 0.01
    finally:
        env.close()
