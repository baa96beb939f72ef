"""Environments stepped by workers: the E environments split into W contiguous shards behind the
``SwarmEnv`` interface (``env.workers``), in local processes or as Ray actors (``env.ray``).

Each shard seeds its environments with their own slots of the serial seed tree
(``SwarmEnv.seed_slots``), so a pool steps bit for bit as one ``SwarmEnv`` of all E environments
does, on either backend and either transport. Every array a step moves has a fixed place in one
block (``block_layout``: actions in; observations, rewards, flags, step info, episode statistics
and the scene arrays out). Locally the parent steps the first shard itself and W - 1 worker
processes the others, all through that block in shared memory: a step is a one-word message to each
worker and a one-word reply, nothing pickled. Ray actors (one per shard), which
may sit on other machines, return their shard's part of it through Ray's object store. Local
workers are spawned (no forked MuJoCo or GL state) and die with their parent.
"""

from __future__ import annotations

import contextlib
import io
import multiprocessing
import os
import traceback
from collections.abc import Iterator
from dataclasses import dataclass
from multiprocessing import shared_memory
from typing import Any

import numpy as np

from mjswarm.envs.config import EnvConfig
from mjswarm.envs.core import Observation, StepResult, episode_keys
from mjswarm.heap import release_free_memory
from mjswarm.layout import Layout, LayoutGenerator
from mjswarm.scenarios import make_scenario, scenario_type
from mjswarm.sensing.occupancy import OccupancyRaster
from mjswarm.typedconfig import from_dict, to_dict

OBS_FIELDS = ("lidar", "positions", "grid", "features", "elapsed")
INFO_FIELDS = ("found", "collided", "agent_collisions", "obstacle_collisions", "physics_reset")
STEP_FIELDS = ("rewards", "terminated", "truncated", *INFO_FIELDS)
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Thread-count variables a spawned worker starts with set to 1 (read when numpy and torch load)."""


class WorkerDied(RuntimeError):
    """A worker process or Ray actor of a pool is gone; ``shard`` is its index, ``exitcode`` the process's exit
    status (negative: the signal that killed it; None: unknown, e.g. a Ray actor)."""

    def __init__(self, shard: int, exitcode: int | None, detail: str = "") -> None:
        self.shard, self.exitcode = shard, exitcode
        super().__init__(f"env worker {shard} died (exit code {exitcode}){': ' + detail if detail else ''}")


@contextlib.contextmanager
def single_threaded_children() -> Iterator[None]:
    """Processes started inside the block start with ``THREAD_VARS`` set to 1; this process's are restored.
    A worker is one core's worth of work: math libraries that start a thread per core in every worker
    (OpenMP, OpenBLAS) oversubscribe the machine and spin (measured: 2 workers slower than 1 without this)."""
    saved = {k: os.environ.get(k) for k in THREAD_VARS}
    os.environ.update(dict.fromkeys(THREAD_VARS, "1"))
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
SCENE_FIELDS = ("state_positions", "targets", "targets_valid", "targets_alive", "obstacles", "obstacles_valid")


@dataclass(frozen=True)
class Field:
    """One array of the shared block: ``[E, *shape]`` of ``dtype`` at byte ``offset``."""

    name: str
    dtype: str
    shape: tuple[int, ...]
    offset: int = 0


def block_layout(cfg: EnvConfig) -> tuple[list[Field], int]:
    """The shared block's arrays for ``cfg`` and its size in bytes (each array 64-byte aligned)."""
    n = cfg.num_agents
    capacity, num_obstacles = LayoutGenerator(cfg.layout, n, cfg.rover_radius).capacity()
    num_targets = make_scenario(cfg, 1, capacity).targets.shape[1]  # what the scenario keeps (coverage: none)
    obs: list[tuple[str, str, tuple[int, ...]]] = [("lidar", "float32", (n, cfg.obs_dim)),
                                                   ("positions", "float32", (n, 2))]
    if cfg.occupancy_grid:
        raster = OccupancyRaster(tuple(float(v) for v in cfg.layout.map_size), cfg.grid_cells)
        obs.append(("grid", "uint8", (3, *raster.shape)))
    if cfg.features.dim:
        obs.append(("features", "float32", (n, cfg.features.dim)))
    obs.append(("elapsed", "int64", ()))
    specs = [*obs, *[(f"final_{name}", dt, shape) for name, dt, shape in obs],
             ("actions", "float64", (n, 2)), ("rewards", "float32", (n,)), ("terminated", "bool", ()),
             ("truncated", "bool", ()), ("found", "int64", (n,)), ("collided", "bool", (n,)),
             ("agent_collisions", "int64", ()), ("obstacle_collisions", "int64", ()), ("physics_reset", "bool", ()),
             *[(f"episode_{k}", "float64", ()) for k in episode_keys(scenario_type(cfg.scenario))],
             ("episode_done", "bool", ()),
             ("state_positions", "float64", (n, 2)), ("targets", "float64", (num_targets, 2)),
             ("targets_valid", "bool", (num_targets,)), ("targets_alive", "bool", (num_targets,)),
             ("obstacles", "float64", (num_obstacles, 4)), ("obstacles_valid", "bool", (num_obstacles,))]
    fields, offset = [], 0
    for name, dtype, shape in specs:
        fields.append(Field(name, dtype, shape, offset))
        size = cfg.num_envs * int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize
        offset += -(-size // 64) * 64
    return fields, max(offset, 64)


def block_views(buf: Any, fields: list[Field], num_envs: int) -> dict[str, np.ndarray]:
    """Numpy views of every array of the block in ``buf`` (shared memory or a plain bytearray)."""
    return {f.name: np.ndarray((num_envs, *f.shape), dtype=f.dtype, buffer=buf, offset=f.offset) for f in fields}


def shards(num_envs: int, workers: int) -> list[tuple[int, int]]:
    """(first env, env count) of each worker: contiguous, sizes differing by at most one."""
    parts = np.array_split(np.arange(num_envs), min(workers, num_envs))
    return [(int(p[0]), len(p)) for p in parts]


def _to_bytes(state: Any) -> bytes:
    import torch

    buf = io.BytesIO()
    torch.save(state, buf)
    return buf.getvalue()


def _from_bytes(data: bytes) -> Any:
    import torch

    return torch.load(io.BytesIO(data), weights_only=True)


# ----------------------------------------------------------------------------------------- worker side
class Shard:
    """Environments [first, first + count) of a pool: their own env, writing into ``views`` (that slice of
    the block) what each command produces."""

    def __init__(self, cfg_data: dict, first: int, count: int, autoreset: bool) -> None:
        from mjswarm.envs import make_env

        cfg = from_dict(EnvConfig, cfg_data, "env")
        local = from_dict(EnvConfig, {**cfg_data, "num_envs": count, "workers": 1, "ray": None}, "env")
        self.env = make_env(local, autoreset=autoreset)
        self.base = getattr(self.env, "env", self.env)  # under ActionLatency
        self.base.seed_slots = (first, cfg.num_envs)
        self.keys = episode_keys(self.base.scenario)
        self.views: dict[str, np.ndarray] = {}

    def serve(self, cmd: str, arg: Any) -> Any:
        v, env = self.views, self.env
        if cmd == "step":
            res = env.step(v["actions"])
            self._write_obs(res.obs)
            v["rewards"][...], v["terminated"][...], v["truncated"][...] = res.rewards, res.terminated, res.truncated
            for name in INFO_FIELDS:
                v[name][...] = res.info[name]
            episode = res.info["episode"]
            stats = episode if episode is not None else self.base._stats  # not-done envs: their running statistics
            for k in self.keys:
                v[f"episode_{k}"][...] = stats[k]
            v["episode_done"][...] = False if episode is None else episode["done"]
            if episode is not None:  # new layouts were compiled: give the old models' freed memory back
                release_free_memory()
            self._write_obs(res.info["final_obs"] if res.info["final_obs"] is not None else res.obs, "final_")
            self._write_scene()
            reasons = getattr(self.base, "last_unstable_reasons", None)
            return episode is not None, (list(reasons) if reasons is not None and res.info["physics_reset"].any()
                                         else None)
        if cmd == "reset":
            self._write_obs(env.reset(arg))
        elif cmd == "observe":
            self._write_obs(env.observe())
        elif cmd == "set_layout":
            env.set_layout(*arg)
            self._write_obs(env.observe())
        elif cmd == "state_dict":
            return _to_bytes(env.state_dict())
        elif cmd == "load_state_dict":
            env.load_state_dict(_from_bytes(arg))
        elif cmd == "resumable":
            return bool(env.resumable)
        elif cmd == "resources":
            from mjswarm.gl import live_contexts

            return {"pid": os.getpid(), "gl_contexts": live_contexts()}
        elif cmd != "close":
            raise ValueError(f"unknown worker command {cmd!r}")
        self._write_scene()
        return None

    def _write_obs(self, obs: Observation, prefix: str = "") -> None:
        for name in OBS_FIELDS:
            value = getattr(obs, name)
            if value is not None and prefix + name in self.views:
                self.views[prefix + name][...] = value

    def _write_scene(self) -> None:
        self.views["state_positions"][...] = self.base.positions
        for name in SCENE_FIELDS[1:]:
            self.views[name][...] = getattr(self.base, name)

    def close(self) -> None:
        self.env.close()


def _process_worker(cfg_data: dict, first: int, count: int, autoreset: bool, shm_name: str, conn: Any) -> None:
    """A local worker: serves its shard's commands over ``conn``, through the parent's shared block."""
    import signal

    from mjswarm.processes import die_with_parent

    die_with_parent()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGUSR1):  # sent to the whole job: the parent decides
        signal.signal(sig, signal.SIG_IGN)
    try:
        shm = shared_memory.SharedMemory(name=shm_name)
        shard = Shard(cfg_data, first, count, autoreset)
        fields, _ = block_layout(from_dict(EnvConfig, cfg_data, "env"))
        block = block_views(shm.buf, fields, cfg_data["num_envs"])
        shard.views = {k: a[first : first + count] for k, a in block.items()}
        conn.send(("ok", None))
    except BaseException:  # noqa: BLE001 - reported to the parent, which raises it
        conn.send(("error", traceback.format_exc()))
        return
    try:
        while True:
            cmd, arg = conn.recv()
            try:
                conn.send(("ok", shard.serve(cmd, arg)))
            except Exception:  # noqa: BLE001 - reported to the parent, which raises it
                conn.send(("error", traceback.format_exc()))
            if cmd == "close":
                return
    except (EOFError, KeyboardInterrupt):
        return
    finally:
        shard.close()
        shard.views = {}
        shm.close()


class RayShard(Shard):
    """A shard as a Ray actor: its part of the block is its own, returned after each command."""

    OUTPUTS = {"step": (*OBS_FIELDS, *(f"final_{n}" for n in OBS_FIELDS), *STEP_FIELDS, "episode_done")}

    def __init__(self, cfg_data: dict, first: int, count: int, autoreset: bool) -> None:
        super().__init__(cfg_data, first, count, autoreset)
        fields, size = block_layout(from_dict(EnvConfig, {**cfg_data, "num_envs": count}, "env"))
        self.views = block_views(bytearray(size), fields, count)

    def call(self, cmd: str, arg: Any) -> tuple[Any, dict[str, np.ndarray]]:
        if cmd == "step":
            self.views["actions"][...] = arg
        reply = self.serve(cmd, arg)
        names = [*self.OUTPUTS.get(cmd, OBS_FIELDS), *(f"episode_{k}" for k in self.keys), *SCENE_FIELDS]
        return reply, {n: self.views[n] for n in names if n in self.views}


# ----------------------------------------------------------------------------------------- parent side
class WorkerPoolEnv:
    """``cfg.num_envs`` environments in ``cfg.workers`` shards, with the interface of ``SwarmEnv``: local
    processes, or Ray actors on the cluster at ``cfg.ray``."""

    def __init__(self, cfg: EnvConfig, autoreset: bool = True) -> None:
        cfg.validate()
        self.cfg = cfg
        self.autoreset = autoreset
        self.backend = cfg.backend
        self.num_envs, self.num_agents, self.obs_dim = cfg.num_envs, cfg.num_agents, cfg.obs_dim
        self.map_size = tuple(float(v) for v in cfg.layout.map_size)
        self.shards = shards(cfg.num_envs, cfg.workers)
        self.keys = episode_keys(scenario_type(cfg.scenario))
        self.last_unstable_reasons: list[str] = [""] * cfg.num_envs
        self._conns: list[Any] = []
        """Pipes to the worker processes of shards 1, 2, ... (the parent steps shard 0)."""
        self._procs: list[Any] = []
        self._local: Shard | None = None
        self._actors: list[Any] = []
        self._shm: shared_memory.SharedMemory | None = None
        fields, size = block_layout(cfg)
        data = to_dict(cfg)
        try:
            if cfg.ray is None:
                self._shm = shared_memory.SharedMemory(create=True, size=size)
                self._views = block_views(self._shm.buf, fields, cfg.num_envs)
                self._start_processes(data)
            else:
                self._views = block_views(bytearray(size), fields, cfg.num_envs)
                self._start_actors(data, cfg.ray)
            self.resumable = all(self._call("resumable"))
        except BaseException:
            self.close()
            raise
        self.grid_shape = self._views["grid"].shape[1:] if "grid" in self._views else None

    def _start_processes(self, data: dict) -> None:
        with single_threaded_children():
            self._spawn(multiprocessing.get_context("spawn"), data)
        # The parent steps the first shard itself while the workers step theirs: W processes for W shards, so
        # a pool as large as the machine never has a process more than it has cores.
        first, count = self.shards[0]
        self._local = Shard(data, first, count, self.autoreset)
        self._local.views = {k: a[first : first + count] for k, a in self._views.items()}
        self._gather(range(1, len(self.shards)))

    def _spawn(self, ctx: Any, data: dict) -> None:
        for k in range(1, len(self.shards)):
            conn, proc = self._spawn_one(ctx, data, k)
            self._conns.append(conn)
            self._procs.append(proc)

    def _spawn_one(self, ctx: Any, data: dict, k: int) -> tuple[Any, Any]:
        first, count = self.shards[k]
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_process_worker, daemon=True, name=f"mjswarm-env-{first}",
                           args=(data, first, count, self.autoreset, self._shm.name, child))
        proc.start()
        child.close()
        return parent, proc

    def restart(self, k: int, seed: int) -> Observation:
        """Start shard ``k``'s worker again after ``WorkerDied``: a new process (or Ray actor) whose environments
        begin fresh episodes from ``seed`` (their slots of it, as ``reset(seed)`` gives them); the other shards go
        on where they are. Returns the observation of every environment."""
        if k == 0 and not self._actors:
            raise ValueError("shard 0 is stepped by this process; it cannot die on its own")
        data = to_dict(self.cfg)
        if self._actors:
            with contextlib.suppress(Exception):
                self._ray.kill(self._actors[k])
            first, count = self.shards[k]
            actor = self._ray.remote(num_cpus=1, max_restarts=0)(RayShard)
            self._actors[k] = actor.remote(data, first, count, self.autoreset)
        else:
            old, proc = self._conns[k - 1], self._procs[k - 1]
            old.close()
            proc.join(timeout=5)
            if proc.is_alive():
                proc.kill()
                proc.join()
            with single_threaded_children():
                self._conns[k - 1], self._procs[k - 1] = self._spawn_one(multiprocessing.get_context("spawn"), data, k)
            self._gather([k])
        self._call("reset", seed, only=k)
        return self._obs()

    def _start_actors(self, data: dict, address: str) -> None:
        from mjswarm.processes import connect_ray

        self._ray, self._ray_owned = connect_ray(address, len(self.shards), "env.ray")
        actor = self._ray.remote(num_cpus=1, max_restarts=0)(RayShard)
        self._actors = [actor.remote(data, first, count, self.autoreset) for first, count in self.shards]

    # ------------------------------------------------------------------ transport
    def _gather(self, ids: Any, dead: dict[int, int | None] | None = None) -> list[Any]:
        """The replies of the worker processes of shards ``ids`` (>= 1), in order; every live worker's reply is
        read before a death (``WorkerDied``, ``dead`` holding shards already found gone) or an error is raised,
        so the pipes stay in step."""
        dead = dict(dead or {})
        replies, errors = [], []
        for k in ids:
            if k in dead:
                replies.append(None)
                continue
            try:
                status, value = self._conns[k - 1].recv()
            except (EOFError, OSError):  # OSError: ConnectionResetError from a worker killed mid-reply
                self._procs[k - 1].join(timeout=5)
                dead[k] = self._procs[k - 1].exitcode
                status, value = "dead", None
            if status == "error":
                errors.append(value)
            replies.append(value)
        if dead:
            k = min(dead)
            raise WorkerDied(k, dead[k])
        if errors:
            raise RuntimeError(f"env worker failed:\n{errors[0]}")
        return replies

    def _call(self, cmd: str, arg: Any = None, only: int | None = None) -> list[Any]:
        """Run ``cmd`` on every shard (or shard ``only``); their replies, the block updated."""
        ids = range(len(self.shards)) if only is None else [only]
        if self._actors:
            refs = []
            for k in ids:
                first, count = self.shards[k]
                part = self._views["actions"][first : first + count] if cmd == "step" else arg
                refs.append(self._actors[k].call.remote(cmd, part))
            from ray.exceptions import RayActorError

            results, failure = [], None
            for k, ref in zip(ids, refs, strict=True):
                try:
                    results.append(self._ray.get(ref))
                except RayActorError as exc:  # the actor's process or node is gone
                    failure = failure or WorkerDied(k, None, str(exc).strip().splitlines()[0])
                except Exception as exc:  # RayTaskError: the shard raised
                    failure = failure or RuntimeError(f"env worker failed: {exc}")
            if failure is not None:
                raise failure
            for k, (_, arrays) in zip(ids, results, strict=True):
                first, count = self.shards[k]
                for name, value in arrays.items():
                    self._views[name][first : first + count] = value
            return [reply for reply, _ in results]
        remote = [k for k in ids if k != 0]
        dead: dict[int, int | None] = {}
        for k in remote:
            try:
                self._conns[k - 1].send((cmd, arg))
            except OSError:  # BrokenPipeError: the worker is gone
                self._procs[k - 1].join(timeout=5)
                dead[k] = self._procs[k - 1].exitcode
        local, failure = None, None
        if 0 in ids:
            try:  # shard 0 steps here meanwhile
                local = self._local.serve(cmd, arg)
            except Exception as exc:  # noqa: BLE001 - raised once the workers have answered
                failure = exc
        replies = self._gather(remote, dead)
        if failure is not None:
            raise failure
        return [local, *replies] if 0 in ids else replies

    def _obs(self, prefix: str = "") -> Observation:
        get = lambda name: self._views[prefix + name].copy() if prefix + name in self._views else None  # noqa: E731
        return Observation(get("lidar"), get("positions"), get("grid"), get("features"), get("elapsed"))

    # ------------------------------------------------------------------ SwarmEnv interface
    def reset(self, seed: int | None = None) -> Observation:
        """As ``SwarmEnv.reset``: a None seed draws fresh entropy, shared by every shard."""
        self._call("reset", np.random.SeedSequence().entropy if seed is None else seed)
        return self._obs()

    def step(self, actions: np.ndarray) -> StepResult:
        actions = np.asarray(actions, dtype=np.float64)
        expected = (self.num_envs, self.num_agents, 2)
        if actions.shape != expected:
            raise ValueError(f"actions must have shape {expected} (envs, agents, dx/dy), got {actions.shape}")
        v = self._views
        v["actions"][...] = actions
        replies = self._call("step")
        for (first, count), (_, reasons) in zip(self.shards, replies, strict=True):
            if reasons is not None:
                self.last_unstable_reasons[first : first + count] = reasons
        info: dict[str, Any] = {name: v[name].copy() for name in INFO_FIELDS}
        info["final_obs"] = info["episode"] = None
        if any(done for done, _ in replies):
            info["episode"] = {k: v[f"episode_{k}"].copy() for k in self.keys}
            info["episode"]["done"] = v["episode_done"].copy()
            if self.autoreset:
                info["final_obs"] = self._obs("final_")
        return StepResult(self._obs(), v["rewards"].copy(), v["terminated"].copy(), v["truncated"].copy(), info)

    def observe(self) -> Observation:
        self._call("observe")
        return self._obs()

    def resources(self) -> list[dict[str, int]]:
        """Per shard: the process stepping it (``pid``; shard 0: this process, unless on Ray) and the GL contexts
        open there (``gl_contexts``)."""
        return list(self._call("resources"))

    def pids(self) -> list[int]:
        """The process id stepping each shard."""
        return [r["pid"] for r in self.resources()]

    def set_layout(self, i: int, layout: Layout) -> None:
        """Start environment ``i`` on a given layout (in the shard that holds it)."""
        for k, (first, count) in enumerate(self.shards):
            if first <= i < first + count:
                self._call("set_layout", (i - first, layout), only=k)
                return
        raise IndexError(f"environment {i} out of range [0, {self.num_envs})")

    def state_dict(self) -> dict:
        """Every shard's full state (as ``SwarmEnv.state_dict``), loadable with weights_only=True."""
        return {"backend": self.backend, "shards": [list(s) for s in self.shards],
                "workers": [_from_bytes(b) for b in self._call("state_dict")]}

    def load_state_dict(self, state: dict) -> None:
        if state.get("shards") != [list(s) for s in self.shards]:
            saved = state.get("shards", "none (a serial environment's)")
            raise ValueError(f"saved environment state holds worker shards {saved}; this pool of "
                             f"env.workers={self.cfg.workers} has {[list(s) for s in self.shards]}")
        for k, sub in enumerate(state["workers"]):
            self._call("load_state_dict", _to_bytes(sub), only=k)

    # the scene arrays of every environment, as the serial env keeps them (evaluation records trajectories)
    positions = property(lambda self: self._views["state_positions"])
    targets = property(lambda self: self._views["targets"])
    targets_valid = property(lambda self: self._views["targets_valid"])
    targets_alive = property(lambda self: self._views["targets_alive"])
    obstacles = property(lambda self: self._views["obstacles"])
    obstacles_valid = property(lambda self: self._views["obstacles_valid"])

    def close(self) -> None:
        """Stop the workers and free the shared block (idempotent)."""
        for conn in self._conns:
            try:
                conn.send(("close", None))
                conn.recv()
            except (OSError, EOFError):
                pass
            conn.close()
        for proc in self._procs:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.kill()
        if self._local is not None:
            self._local.close()
            self._local.views = {}
            self._local = None
        for actor in self._actors:
            self._ray.kill(actor)
        if self._actors and self._ray_owned:
            self._ray.shutdown()
        self._conns, self._procs, self._actors = [], [], []
        if self._shm is not None:
            self._views = {}
            self._shm.close()
            self._shm.unlink()
            self._shm = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass
