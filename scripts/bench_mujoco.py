"""Benchmark the MuJoCo backend; prints one JSON object.

guidance_steps_per_s: env steps per wall-clock second of one env (7 rovers, 140 targets, 15 rocks, LIDAR and the
occupancy grid included) per rover model and occupancy mode, with the process pinned to one core
(llvmpipe's render threads too); rays_per_s: the mj_multiRay LIDAR alone, on that core;
workers: total env steps/s of --envs slide envs in 1, 2, ... worker processes (env.workers) on every core;
workers_diffdrive: the same for the diffdrive rover; threads: the same envs in one process, stepped by
1, 2, ... physics threads (env.mujoco.workers).
guidance_steps_per_cpu_s: the same per second of this process's CPU time, the fairer number
when the machine is shared (see load_average_at_start). Each number is the median of --repeats runs;
cpu_steal_percent is the time the hypervisor took for other guests meanwhile, and
reference_bare_rovers_steps_per_s the guidance step of 7 bare slide rovers at 0.005 s (physics
only), the machine-speed reference DESIGN.md quotes (~1,100) to read the other numbers against.
terrain_raster / diffdrive_terrain_raster: the slide / diffdrive rover on env.mujoco.world=terrain (the
layout's heightfield, ground-relative LIDAR), raster occupancy.

    .venv/bin/python scripts/bench_mujoco.py [--steps 200] [--envs 16] [--workers 1 2] [--cpu 0] [--repeats 3]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import time
from collections.abc import Iterator

from mjswarm.gl import select_gl_backend  # noqa: E402

select_gl_backend(strict=False)  # before mujoco is first imported

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from mjswarm.envs import make_env  # noqa: E402
from mjswarm.envs.config import EnvConfig  # noqa: E402
from mjswarm.envs.mujoco.rover import load_rover  # noqa: E402
from mjswarm.envs.mujoco.scene import add_rovers  # noqa: E402


def env_config(rover: str, occupancy: str, num_envs: int = 1, workers: int = 1, world: str = "flat",
               threads: int = 1) -> EnvConfig:
    cfg = EnvConfig(backend="mujoco", num_envs=num_envs, num_agents=7, occupancy=occupancy)
    cfg.layout.mode = "fixed"  # thesis Table 1: 140 targets, 15 rocks
    cfg.max_steps = 100
    cfg.mujoco.rover = rover
    cfg.workers = workers
    cfg.mujoco.workers = threads
    cfg.mujoco.world = world
    return cfg


def steps_per_s(cfg: EnvConfig, steps: int, repeats: int = 1, seed: int = 0) -> tuple[float, float]:
    """(env steps per wall-clock second, per second of this process's CPU time), each the median
    over ``repeats`` timed runs of ``steps`` steps: the shared machine's speed drifts."""
    env = make_env(cfg)
    try:
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        for _ in range(5):  # warm-up: renderer, caches
            env.step(rng.uniform(-2, 2, (cfg.num_envs, cfg.num_agents, 2)))
        wall, cpu = [], []
        n = cfg.num_envs * steps
        for _ in range(repeats):
            actions = rng.uniform(-2, 2, (steps, cfg.num_envs, cfg.num_agents, 2))
            start, cpu_start = time.perf_counter(), time.process_time()
            for k in range(steps):
                env.step(actions[k])
            wall.append(n / (time.perf_counter() - start))
            cpu.append(n / (time.process_time() - cpu_start))
        return float(np.median(wall)), float(np.median(cpu))
    finally:
        env.close()


def rays_per_s(repeats: int = 200) -> float:
    cfg = env_config("slide", "raster")
    env = make_env(cfg)
    try:
        env.reset(seed=0)
        env._scan_lidar()
        start = time.perf_counter()
        for _ in range(repeats):
            env._scan_lidar()
        rays = repeats * cfg.num_envs * cfg.num_agents * 3 * cfg.lidar_beams
        return rays / (time.perf_counter() - start)
    finally:
        env.close()


REFERENCE_TIMESTEP = 0.005
"""DESIGN.md measured ~1,100 bare guidance steps/s at this timestep on this machine class."""


def bare_rovers_per_s(repeats: int = 3, steps: int = 200) -> float:
    """Guidance steps/s of 7 slide rovers alone on a plane at 0.005 s (no rocks, markers, sensors,
    LIDAR or task logic): the machine-speed reference DESIGN.md quotes (~1,100 on this machine
    class), to read the other numbers against on a host whose speed drifts."""
    cfg = env_config("slide", "raster")
    spec = mujoco.MjSpec()
    spec.option.timestep = REFERENCE_TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[60, 60, 1])
    add_rovers(spec, load_rover(cfg), np.array([[20.0 + 10 * i, 50.0] for i in range(cfg.num_agents)]))
    model = spec.compile()
    data = mujoco.MjData(model)
    substeps = round(cfg.mujoco.guidance_period / REFERENCE_TIMESTEP)
    rng = np.random.default_rng(0)
    best = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            data.ctrl[:] = data.qpos + rng.uniform(-2, 2, model.nu)  # a fresh setpoint per guidance step
            mujoco.mj_step(model, data, substeps)
        best.append(steps / (time.perf_counter() - start))
    return float(np.median(best))


def cpu_times() -> list[int] | None:
    """The machine's aggregate CPU jiffies from /proc/stat (None where there is none)."""
    try:
        with open("/proc/stat") as f:
            return [int(v) for v in f.readline().split()[1:]]
    except OSError:
        return None


def steal_percent(before: list[int] | None, after: list[int] | None) -> float | None:
    """Share of CPU time the hypervisor gave to other guests between two cpu_times() readings:
    on a shared VM it slows every number here (index 7 of /proc/stat's cpu line is steal)."""
    if before is None or after is None or len(before) < 8:
        return None
    delta = [b - a for a, b in zip(before, after, strict=True)]
    total = sum(delta[:8])
    return round(100.0 * delta[7] / total, 1) if total else None


@contextlib.contextmanager
def pinned(cpu: int) -> Iterator[None]:
    """Run the block on one core; threads started inside (llvmpipe's) inherit the pin."""
    every = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {cpu})
    try:
        yield
    finally:
        os.sched_setaffinity(0, every)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=200, help="timed env steps per slide measurement")
    p.add_argument("--envs", type=int, default=16, help="environments for the worker scaling runs (a training's 16)")
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker-process (and thread) counts")
    p.add_argument("--cpu", type=int, default=0, help="the core the one-env measurements run on")
    p.add_argument("--repeats", type=int, default=3, help="timed runs per measurement; the median is printed")
    args = p.parse_args()
    load, jiffies = os.getloadavg()[0], cpu_times()
    result: dict = {"guidance_steps_per_s": {}, "guidance_steps_per_cpu_s": {}}
    with pinned(args.cpu):
        for rover in ("slide", "diffdrive"):
            steps = args.steps if rover == "slide" else max(20, args.steps // 5)
            for occupancy in ("raster", "rendered"):
                wall, cpu = steps_per_s(env_config(rover, occupancy), steps, args.repeats)
                result["guidance_steps_per_s"][f"{rover}_{occupancy}"] = round(wall, 1)
                result["guidance_steps_per_cpu_s"][f"{rover}_{occupancy}"] = round(cpu, 1)
        for rover, key in (("slide", "terrain_raster"), ("diffdrive", "diffdrive_terrain_raster")):
            steps = args.steps if rover == "slide" else max(20, args.steps // 5)
            wall, cpu = steps_per_s(env_config(rover, "raster", world="terrain"), steps, args.repeats)
            result["guidance_steps_per_s"][key] = round(wall, 1)
            result["guidance_steps_per_cpu_s"][key] = round(cpu, 1)
        result["rays_per_s"] = round(rays_per_s())
        result["reference_bare_rovers_steps_per_s"] = round(bare_rovers_per_s(args.repeats), 1)
    def scaling(rover: str, steps: int, **kw: int) -> dict[str, float]:
        return {str(w): round(steps_per_s(env_config(rover, "raster", args.envs, **{k: w for k in kw}), steps,
                                          args.repeats)[0], 1) for w in args.workers}

    result["workers"] = scaling("slide", args.steps // 2, workers=1)
    result["workers_diffdrive"] = scaling("diffdrive", max(10, args.steps // 10), workers=1)
    result["threads"] = scaling("slide", args.steps // 2, threads=1)
    most, one = result["workers"][str(args.workers[-1])], result["workers"][str(args.workers[0])]
    result["workers_ratio"] = round(most / one, 2)
    result["workers_setup"] = (
        f"raster occupancy, {args.envs} envs, total env steps/s on {len(os.sched_getaffinity(0))} cores; workers: "
        "processes (env.workers), threads: physics threads in one process (env.mujoco.workers)"
    )
    for rover in ("slide", "diffdrive"):
        mj = env_config(rover, "raster").mujoco
        result.setdefault("guidance_period_s", {})[rover] = mj.guidance_period
        result.setdefault("timestep_s", {})[rover] = mj.physics_timestep
    result["cpu_count"] = os.cpu_count()
    result["load_average_at_start"] = round(load, 2)
    result["cpu_steal_percent"] = steal_percent(jiffies, cpu_times())
    print(json.dumps(result))


if __name__ == "__main__":
    main()
