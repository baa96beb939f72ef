"""Benchmark the MuJoCo backend; prints one JSON object.

guidance_steps_per_s: env steps per wall-clock second of one env (7 rovers, 140 targets, 15 rocks, LIDAR and the
occupancy grid included) per rover model and occupancy mode, with the process pinned to one core
(llvmpipe's render threads too); rays_per_s: the mj_multiRay LIDAR alone, on that core;
workers: total env steps/s of --envs slide envs in 1, 2, ... worker processes (env.workers) on every core,
over --scaling-steps steps (several episodes: one episode's layouts cost each shard differently), the
counts' timed runs taken in turn so that their ratio sees one machine speed;
workers_independent: the same envs split the same way into processes that never talk to each other, timed
in turn with the pool: what the cores give to perfectly parallel work at that moment (on a VM two cores
can slow each other down), so workers_ceiling_ratio is the most a pool could scale and
workers_efficiency the pool's share of it;
workers_diffdrive: the same for the diffdrive rover; threads: the same envs in one process, stepped by
1, 2, ... physics threads (env.mujoco.workers), and threads_independent their ceiling, timed in turn with them
as workers_independent is with the pool.
guidance_steps_per_cpu_s: the same per second of this process's CPU time, the fairer number
when the machine is shared (see load_average_at_start). Each number is the median of --repeats runs;
cpu_steal_percent is the time the hypervisor took for other guests meanwhile, and
reference_bare_rovers_steps_per_s the guidance step of 7 bare slide rovers at 0.005 s (physics
only), the machine-speed reference the project's design notes quote (~1,100) to read the other numbers against.
terrain_raster / diffdrive_terrain_raster: the slide / diffdrive rover on env.mujoco.world=terrain (the
layout's heightfield, ground-relative LIDAR), raster occupancy.
physics_only_steps_per_s: the physics of the same work alone, per key of guidance_steps_per_s, on a batch of
--envs envs stepped together in one process on that core (a training's 16): the env's timed run is recorded
(each world's guidance-step start state, warm start and the controls its controller set at every physics
step) and replayed, one ``mujoco.rollout`` call per world and guidance step on the same scenes, with no LIDAR,
occupancy, controller, task logic or health checks; env_steps_per_s_beside_physics_only is the batch's own
env steps/s, timed in turn with the replay, and physics_fraction their ratio (1.0: the environment costs
nothing beyond its physics).
threads_efficiency: the physics-thread pool's 2-thread env steps/s as a share of the independent processes' timed
right after it (its ceiling), per pair, the median over the --repeats x --pairs pairs (threads_efficiency_shares the
shares): the machine's speed drifts by tens of percent within minutes here, so each share is taken from one pair of
runs that saw one speed, where a ratio of two medians mixes runs (a ceiling taken during the process pool's runs,
as workers_ceiling_ratio is, can differ from the threads' own). The independent processes start and warm up once
per measurement and wait between their timed runs, so every pair is two back-to-back runs. workers_efficiency the
same for the process pool. Ceilings are timed for the largest count of --workers.

    .venv/bin/python scripts/bench_mujoco.py [--steps 200] [--envs 16] [--workers 1 2] [--scaling-steps 300]
                                             [--cpu 0] [--repeats 3] [--pairs 3]
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import multiprocessing
import os
import time
from collections.abc import Iterator
from typing import Any

from mjswarm.gl import select_gl_backend  # noqa: E402

select_gl_backend(strict=False)  # before mujoco is first imported

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import rollout  # noqa: E402

from mjswarm.envs import SwarmEnv, make_env  # noqa: E402
from mjswarm.envs.config import EnvConfig  # noqa: E402
from mjswarm.envs.mujoco import guidance, native_steps  # noqa: E402
from mjswarm.envs.mujoco.env import MujocoSwarmEnv  # noqa: E402
from mjswarm.envs.mujoco.rover import load_rover  # noqa: E402
from mjswarm.envs.mujoco.scene import add_rovers  # noqa: E402
from mjswarm.envs.mujoco.world import World  # noqa: E402
from mjswarm.envs.workers import shards, single_threaded_children  # noqa: E402
from mjswarm.native_team import SERIAL  # noqa: E402
from mjswarm.typedconfig import from_dict, to_dict  # noqa: E402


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
    return interleaved_steps_per_s([cfg], steps, repeats, seed)[0]


def interleaved_steps_per_s(cfgs: list[EnvConfig], steps: int, repeats: int = 1,
                            seed: int = 0) -> list[tuple[float, float]]:
    """``steps_per_s`` of each config, their environments open together and their timed runs taken in
    turn (config 1, 2, ..., 1, 2, ...): a ratio between configs then sees the same drift of the machine."""
    envs = [make_env(cfg) for cfg in cfgs]
    try:
        rngs = [warm_up(env, cfg, seed) for env, cfg in zip(envs, cfgs, strict=True)]
        rates: list[list[tuple[float, float]]] = [[] for _ in cfgs]
        for _ in range(repeats):
            for i, (env, cfg, rng) in enumerate(zip(envs, cfgs, rngs, strict=True)):
                rates[i].append(timed_run(env, cfg, rng, steps))
        return [(float(np.median([w for w, _ in r])), float(np.median([c for _, c in r]))) for r in rates]
    finally:
        for env in envs:
            env.close()


def warm_up(env: SwarmEnv, cfg: EnvConfig, seed: int) -> np.random.Generator:
    """Reset ``env`` and step it a few times (renderer, caches); the generator of its actions."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        env.step(rng.uniform(-2, 2, (cfg.num_envs, cfg.num_agents, 2)))
    return rng


def timed_run(env: SwarmEnv, cfg: EnvConfig, rng: np.random.Generator, steps: int) -> tuple[float, float]:
    """(env steps per wall-clock second, per CPU second of this process) over ``steps`` random steps."""
    actions = rng.uniform(-2, 2, (steps, cfg.num_envs, cfg.num_agents, 2))
    start, cpu_start = time.perf_counter(), time.process_time()
    for a in actions:
        env.step(a)
    n = cfg.num_envs * steps
    return n / (time.perf_counter() - start), n / (time.process_time() - cpu_start)


def _independent_shard(cfg_data: dict, steps: int, seed: int, barrier: Any, conn: Any) -> None:
    """One process of ``IndependentShards``: its envs, warmed up once, stepped ``steps`` times after the barrier
    each time the parent says "run" (the span it took sent back), until it says "stop"."""
    cfg = from_dict(EnvConfig, cfg_data, "env")
    env = make_env(cfg)
    try:
        rng = warm_up(env, cfg, seed)
        while conn.recv() == "run":
            actions = rng.uniform(-2, 2, (steps, cfg.num_envs, cfg.num_agents, 2))
            barrier.wait()
            start = time.perf_counter()  # CLOCK_MONOTONIC: one clock for every process of the machine
            for a in actions:
                env.step(a)
            conn.send((start, time.perf_counter()))
    finally:
        env.close()


class IndependentShards:
    """``cfg``'s envs split as a pool of ``procs`` workers splits them, but each part in a process of its own that
    never talks to the others, kept alive between timed runs: what the machine's cores give to perfectly
    parallel work right now, the ceiling a pool's scaling is read against (a VM's cores can slow each other
    down). The processes start (and warm up) once, so a ceiling can be timed right beside each run it is read
    against, as often as needed."""

    def __init__(self, cfg: EnvConfig, procs: int, steps: int, seed: int = 0) -> None:
        ctx = multiprocessing.get_context("spawn")
        self._barrier = barrier = ctx.Barrier(procs)  # kept: the children unpickle it after this returns
        one = dataclasses.replace(cfg.mujoco, workers=1)  # a process of its own runs one physics thread
        parts = [to_dict(dataclasses.replace(cfg, num_envs=count, workers=1, mujoco=one))
                 for _, count in shards(cfg.num_envs, procs)]
        self.env_steps = cfg.num_envs * steps
        self._conns, self._children = [], []
        with single_threaded_children():  # as the pool's workers run
            for k, part in enumerate(parts):
                ours, theirs = ctx.Pipe()
                child = ctx.Process(target=_independent_shard, args=(part, steps, seed + k, barrier, theirs))
                child.start()
                self._conns.append(ours)
                self._children.append(child)

    def steps_per_s(self) -> float:
        """Env steps/s of one timed run of every process at once (from the first start to the last end)."""
        for conn in self._conns:
            conn.send("run")
        spans = [conn.recv() for conn in self._conns]
        return self.env_steps / (max(end for _, end in spans) - min(start for start, _ in spans))

    def close(self) -> None:
        for conn in self._conns:
            with contextlib.suppress(OSError):
                conn.send("stop")
        for child in self._children:
            child.join(timeout=60)
            if child.is_alive():
                child.kill()

    def __enter__(self) -> IndependentShards:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclasses.dataclass
class GuidanceRecord:
    """One world's guidance step as the physics saw it: where it started and the controls of every step."""

    model: Any
    state: np.ndarray
    warmstart: np.ndarray
    controls: list[np.ndarray]


@contextlib.contextmanager
def recording(records: list[GuidanceRecord]) -> Iterator[None]:
    """Record every world's guidance step of the block into ``records`` (its start state and per-step
    controls): ``MujocoSwarmEnv._apply_guidance`` starts one per world, each ``guidance.run_chunk`` adds the
    controls of its chunk per world (those it writes, over the rest of the world's ``ctrl``)."""
    apply, run_chunk = MujocoSwarmEnv._apply_guidance, guidance.run_chunk
    state_kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    current: dict[int, tuple[World, GuidanceRecord]] = {}  # by MjData address

    def recorded_apply(self: MujocoSwarmEnv, actions: np.ndarray) -> Any:
        for world in self.worlds:
            state = np.empty(mujoco.mj_stateSize(world.model, state_kind))
            mujoco.mj_getState(world.model, world.data, state, state_kind)
            record = GuidanceRecord(world.model, state, world.data.qacc_warmstart.copy(), [])
            current[world.data._address] = world, record
            records.append(record)
        return apply(self, actions)

    def recorded_chunk(world: World, handles: np.ndarray, nstep: int, team: Any = SERIAL,
                       controls: np.ndarray | None = None, finish: bool = False) -> Any:
        for k, row in enumerate(handles):  # the controls are held for the chunk
            stepped, record = current[int(row[native_steps.DATA])]
            ctrl = stepped.data.ctrl.copy()
            if controls is not None:
                ctrl[world.controller.actuators.ravel()] = controls[k]
            record.controls.append(np.repeat(ctrl[None], nstep, axis=0))
        return run_chunk(world, handles, nstep, team, controls, finish)

    MujocoSwarmEnv._apply_guidance, guidance.run_chunk = recorded_apply, recorded_chunk
    try:
        yield
    finally:
        MujocoSwarmEnv._apply_guidance, guidance.run_chunk = apply, run_chunk


def physics_only_steps_per_s(cfg: EnvConfig, steps: int, repeats: int = 1, seed: int = 0) -> tuple[float, float]:
    """(the env's env steps/s, the same guidance steps' physics alone per s) of ``cfg`` (its ``num_envs``
    envs stepped together): the env's timed run is recorded, then its physics replayed, one rollout per world
    and guidance step, ``repeats`` times in turn with the env's own timed runs; medians."""
    env = make_env(cfg)
    try:
        rng = warm_up(env, cfg, seed)
        env_rates, physics_rates = [], []
        for _ in range(repeats):
            records: list[GuidanceRecord] = []
            with recording(records):
                env_rates.append(timed_run(env, cfg, rng, steps)[0])
            replay = [(r.model, mujoco.MjData(r.model), r.state[None], r.warmstart[None],
                       np.concatenate(r.controls)[None]) for r in records]
            roll = rollout.Rollout(nthread=0)
            out = {id(m): (np.empty((1, c.shape[1], s.shape[1])), np.empty((1, c.shape[1], m.nsensordata)))
                   for m, _, s, _, c in replay}
            start = time.perf_counter()
            for m, d, state, warm, ctrl in replay:
                states, sensors = out[id(m)]
                roll.rollout([m], [d], initial_state=state, control=ctrl, nstep=ctrl.shape[1],
                             initial_warmstart=warm, state=states, sensordata=sensors, skip_checks=True)
            physics_rates.append(len(replay) / (time.perf_counter() - start))
        return float(np.median(env_rates)), float(np.median(physics_rates))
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
"""The project's design notes measured ~1,100 bare guidance steps/s at this timestep on this machine class."""


def bare_rovers_per_s(repeats: int = 3, steps: int = 200) -> float:
    """Guidance steps/s of 7 slide rovers alone on a plane at 0.005 s (no rocks, markers, sensors,
    LIDAR or task logic): the machine-speed reference the design notes quote (~1,100 on this machine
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
    p.add_argument("--scaling-steps", type=int, default=300,
                   help="timed env steps per worker-scaling run (the slide rover's; diffdrive a tenth): several "
                        "100-step episodes, so the shards' layouts average out")
    p.add_argument("--cpu", type=int, default=0, help="the core the one-env measurements run on")
    p.add_argument("--repeats", type=int, default=3, help="timed runs per measurement; the median is printed")
    p.add_argument("--pairs", type=int, default=3,
                   help="timed pairs (pool or threads run, then its ceiling) per repeat of the scaling runs")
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
        result["physics_only_steps_per_s"], result["physics_fraction"] = {}, {}
        result["env_steps_per_s_beside_physics_only"] = {}
        for key, rover, world in (("slide_raster", "slide", "flat"), ("diffdrive_raster", "diffdrive", "flat"),
                                  ("terrain_raster", "slide", "terrain"),
                                  ("diffdrive_terrain_raster", "diffdrive", "terrain")):
            steps = args.steps if rover == "slide" else max(20, args.steps // 5)
            env_rate, physics = physics_only_steps_per_s(env_config(rover, "raster", args.envs, world=world),
                                                         steps, args.repeats)
            result["physics_only_steps_per_s"][key] = round(physics, 1)
            result["env_steps_per_s_beside_physics_only"][key] = round(env_rate, 1)
            # the ratio of two runs taken in turn, so that both see the same machine speed
            result["physics_fraction"][key] = round(env_rate / physics, 3)
        result["rays_per_s"] = round(rays_per_s())
        result["reference_bare_rovers_steps_per_s"] = round(bare_rovers_per_s(args.repeats), 1)
    def pool_scaling(rover: str, steps: int, field: str = "workers") -> tuple[dict[str, float], dict[str, float],
                                                                             list[float]]:
        """The env steps/s per count of worker processes (``field`` workers) or physics threads (threads) and,
        taken in turn with them, the same envs in as many independent processes (the ceiling): medians over
        the repeats' pairs; and per pair the largest count's share of the ceiling timed right after it (the pair
        sees one machine speed; the host drifts by tens of percent between runs)."""
        cfgs = [env_config(rover, "raster", args.envs, **{field: w}) for w in args.workers]
        pool: dict[str, list[float]] = {str(w): [] for w in args.workers}
        most = str(args.workers[-1])
        ceiling: list[float] = []
        envs = [make_env(cfg) for cfg in cfgs]
        try:
            rngs = [warm_up(env, cfg, 0) for env, cfg in zip(envs, cfgs, strict=True)]
            with contextlib.ExitStack() as stack:
                independent = (stack.enter_context(IndependentShards(cfgs[-1], int(most), steps))
                               if int(most) > 1 else None)
                for _ in range(args.repeats * args.pairs):
                    for w, env, cfg, rng in zip(args.workers, envs, cfgs, rngs, strict=True):
                        pool[str(w)].append(timed_run(env, cfg, rng, steps)[0])
                    if independent is not None:
                        ceiling.append(independent.steps_per_s())
        finally:
            for env in envs:
                env.close()
        median = lambda runs: {k: round(float(np.median(v)), 1) for k, v in runs.items()}  # noqa: E731
        shares = [p / c for p, c in zip(pool[most], ceiling, strict=False)]
        return median(pool), median({most: ceiling} if ceiling else {}), shares

    result["workers"], result["workers_independent"], workers_shares = pool_scaling("slide", args.scaling_steps)
    result["workers_diffdrive"], result["workers_diffdrive_independent"], _ = pool_scaling(
        "diffdrive", max(10, args.scaling_steps // 10))
    result["threads"], result["threads_independent"], threads_shares = pool_scaling("slide", args.scaling_steps,
                                                                                    "threads")
    one, most = str(args.workers[0]), str(args.workers[-1])
    result["workers_ratio"] = round(result["workers"][most] / result["workers"][one], 2)
    if most in result["workers_independent"]:
        result["workers_ceiling_ratio"] = round(result["workers_independent"][most] / result["workers"][one], 2)
        result["workers_efficiency"] = round(float(np.median(workers_shares)), 2)
        result["threads_ratio"] = round(result["threads"][most] / result["threads"][one], 2)
        result["threads_ceiling_ratio"] = round(result["threads_independent"][most] / result["threads"][one], 2)
        result["threads_efficiency"] = round(float(np.median(threads_shares)), 2)
        result["threads_efficiency_shares"] = [round(s, 3) for s in threads_shares]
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
