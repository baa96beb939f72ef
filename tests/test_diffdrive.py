"""The diffdrive rover at its defaults (issue #13): it tracks a fine-timestep simulation, its casters are
frictionless, MuJoCo ramps its wheel speeds, and plain velocity servos still drive it."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np
from helpers import make_layout

from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.resources import rover_asset

ROOT = Path(__file__).resolve().parents[1]
FAR = [[95.0, 5.0]]


def _convergence():
    spec = importlib.util.spec_from_file_location("timestep_convergence", ROOT / "scripts" / "timestep_convergence.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def diffdrive_config(num_agents: int = 2, **mj) -> EnvConfig:
    cfg = EnvConfig(backend="mujoco", num_envs=1, num_agents=num_agents, occupancy="raster")
    cfg.mujoco.rover = "diffdrive"
    for key, value in mj.items():
        setattr(cfg.mujoco, key, value)
    return cfg


def test_defaults_stay_within_5cm_of_a_fine_reference():
    """scripts/timestep_convergence.py's three 1.5 s guidance steps, and the first move of a few random
    setpoint pairs, end within 5 cm of a 0.0005 s simulation of the same rover (measured: 0.020, 0.046 and
    0.031 m; 0.011-0.024 m; the rover before issue #13 ended 0.04, 0.25 and 0.27 m off at its 0.002 s)."""
    tc = _convergence()
    assert diffdrive_config().mujoco.physics_timestep == 0.01
    gaps = tc.gaps("diffdrive")
    assert gaps.max() < 0.05, f"the default diffdrive rover ends {gaps.round(3)} m from the 0.0005 s reference"
    rng = np.random.default_rng(0)
    for _ in range(3):
        first = tc.gaps("diffdrive", offsets=rng.uniform(-2.0, 2.0, (1, 2, 2)))
        assert first[0] < 0.05, f"a first move ends {first[0]:.3f} m from the 0.0005 s reference"


def test_casters_are_frictionless():
    """The ground's contact priority must not hand its friction to the casters (they would drag like skids)."""
    env = make_env(diffdrive_config(num_agents=1))
    try:
        env.set_layout(0, make_layout([[50.0, 50.0]], targets=FAR))
        world = env.worlds[0]
        m, d = world.model, world.data
        casters = {m.geom(f"rover0/{name}").id for name in ("caster_front", "caster_back")}
        seen = 0
        for _ in range(200):  # the chassis settles onto a caster
            mujoco.mj_step(m, d)
            for i in range(d.ncon):
                if set(d.contact.geom[i]) & casters:
                    assert d.contact.dim[i] == 1
                    seen += 1
        assert seen, "the chassis should rest on a caster"
    finally:
        env.close()


def test_wheel_speeds_ramp_inside_mujoco():
    """The controller sets ramp rates of at most wheel_accel; MuJoCo integrates the speed setpoints."""
    cfg = diffdrive_config()
    env = make_env(cfg)
    try:
        env.set_layout(0, make_layout([[30.0, 50.0], [60.0, 60.0]], targets=FAR))
        world = env.worlds[0]
        m, d = world.model, world.data
        ctl = world.controller
        assert ctl.ramped
        ctl.set_goal(d, world.positions() + [[5.0, 0.0], [0.0, 5.0]])
        max_rate = cfg.mujoco.wheel_accel / ctl.wheel_radius
        assert np.abs(d.ctrl).max() <= max_rate + 1e-9
        before = d.act.copy()
        for _ in range(cfg.mujoco.control_substeps):
            mujoco.mj_step(m, d)
        np.testing.assert_allclose(d.act - before, d.ctrl * cfg.mujoco.control_substeps * m.opt.timestep, atol=1e-9)
    finally:
        env.close()


def test_plain_velocity_servos_still_drive(tmp_path):
    """A rover file whose wheel servos have no activation gets speed commands (the rover before issue #13)."""
    spec = mujoco.MjSpec.from_file(str(rover_asset("diffdrive.xml")))
    for act in spec.actuators:
        act.dyntype = mujoco.mjtDyn.mjDYN_NONE
        act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.actearly = False
    path = tmp_path / "plain.xml"
    path.write_text(spec.to_xml())
    cfg = diffdrive_config(rover_file=str(path), guidance_period=1.5)
    env = make_env(cfg)
    try:
        env.set_layout(0, make_layout([[30.0, 30.0], [70.0, 70.0]], targets=FAR))
        assert not env.worlds[0].controller.ramped
        r = env.step(np.array([[[2.0, 0.0], [0.0, -2.0]]]))
        setpoint = np.array([[32.0, 30.0], [70.0, 68.0]])
        assert np.linalg.norm(r.obs.positions[0] - setpoint, axis=1).max() < 0.5
    finally:
        env.close()
