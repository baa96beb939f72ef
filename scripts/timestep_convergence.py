"""How far each rover's guidance steps are from a fine-timestep simulation; prints one JSON object.

Two rovers in free space take three guidance steps (fixed setpoint offsets, the diffdrive rover
with 1.5 s guidance periods so a 2 m move can finish); the same steps are simulated at each
timestep and compared with a --reference timestep run of the same model, settings otherwise
equal. For each rover and timestep: max_gap_m, the largest distance of a rover's end position
from the reference's after each step. The defaults (slide 0.01 s, diffdrive 0.01 s) are marked.

    .venv/bin/python scripts/timestep_convergence.py [--timesteps 0.01 0.005 0.002 0.001] [--reference 0.0005]

``gaps`` is what tests and scripts/bench_diffdrive.py reuse: any env.mujoco settings, and MuJoCo
options (``model.opt`` fields such as ``cone`` or ``noslip_iterations``) set on the compiled model.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from mjswarm.envs import make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.layout import Layout

STARTS = np.array([[30.0, 50.0], [60.0, 60.0]])
OFFSETS = np.array([[[2.0, 0.0], [1.5, -1.0]], [[0.0, 2.0], [-2.0, 0.0]], [[-1.0, -1.0], [0.5, 2.0]]])
"""Guidance actions per step [steps, rovers, 2] (m)."""
GUIDANCE_PERIOD = {"slide": 0.5, "diffdrive": 1.5}
REFERENCE_TIMESTEP = 0.0005
"""The timestep taken as converged."""


def apply_options(env: Any, options: Mapping[str, Any] | None) -> None:
    """Set MuJoCo options (``model.opt`` fields, e.g. ``{"cone": 1}``) on every compiled world of ``env``."""
    for world in env.worlds:
        if world is not None:
            for key, value in (options or {}).items():
                setattr(world.model.opt, key, value)


def end_positions(rover: str, timestep: float, mujoco: Mapping[str, Any] | None = None,
                  options: Mapping[str, Any] | None = None, offsets: np.ndarray = OFFSETS) -> np.ndarray:
    """[steps, rovers, 2] rover positions after each guidance step of ``offsets`` [steps, rovers, 2],
    with ``mujoco`` overriding env.mujoco fields and ``options`` set on the compiled model."""
    cfg = EnvConfig(backend="mujoco", num_envs=1, num_agents=len(STARTS), occupancy="raster")
    cfg.mujoco.rover = rover
    cfg.mujoco.guidance_period = GUIDANCE_PERIOD[rover]
    for key, value in (mujoco or {}).items():
        setattr(cfg.mujoco, key, value)
    cfg.mujoco.timestep = timestep
    cfg.mujoco.validate()
    env = make_env(cfg)
    try:
        # One target far away, no rocks: nothing but the rovers' own dynamics.
        layout = Layout(map_size=(100.0, 100.0), agents=STARTS, targets=np.array([[95.0, 5.0]]),
                        obstacles=np.zeros((0, 4)))
        env.set_layout(0, layout)
        apply_options(env, options)
        return np.array([env.step(offset[None]).obs.positions[0].copy() for offset in offsets])
    finally:
        env.close()


def gaps(rover: str, timestep: float | None = None, reference: float = REFERENCE_TIMESTEP,
         mujoco: Mapping[str, Any] | None = None, options: Mapping[str, Any] | None = None,
         offsets: np.ndarray = OFFSETS, reference_ends: np.ndarray | None = None) -> np.ndarray:
    """[steps] the largest distance of a rover's end position from the ``reference``-timestep run after each
    guidance step; ``timestep`` None: the rover's default. ``reference_ends`` reuses a reference run."""
    if timestep is None:
        probe = EnvConfig().mujoco
        probe.rover = rover
        for key, value in (mujoco or {}).items():
            setattr(probe, key, value)
        timestep = probe.physics_timestep
    if reference_ends is None:
        reference_ends = end_positions(rover, reference, mujoco, options, offsets)
    ends = end_positions(rover, timestep, mujoco, options, offsets)
    return np.linalg.norm(ends - reference_ends, axis=-1).max(axis=1)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timesteps", type=float, nargs="+", default=[0.01, 0.005, 0.002, 0.001])
    p.add_argument("--reference", type=float, default=REFERENCE_TIMESTEP, help="the timestep taken as converged")
    args = p.parse_args()
    result: dict = {"reference_timestep_s": args.reference, "guidance_period_s": GUIDANCE_PERIOD}
    for rover in ("slide", "diffdrive"):
        reference = end_positions(rover, args.reference)
        default = EnvConfig().mujoco
        default.rover = rover
        rows = {}
        for timestep in args.timesteps:
            gap = gaps(rover, timestep, args.reference, reference_ends=reference)
            label = f"{timestep:g}" + (" (default)" if timestep == default.physics_timestep else "")
            rows[label] = {"max_gap_m": [round(float(g), 3) for g in gap]}
        result[rover] = rows
    print(json.dumps(result))


if __name__ == "__main__":
    main()
