"""The training loop behind ``mjswarm-train``: iterations, metrics, checkpoints, resume.

Run directory::

    RUN/config.yaml            resolved config (plain YAML; also stored inside every checkpoint)
    RUN/metrics.csv            one row per iteration (columns: metric_columns(env.scenario))
    RUN/tb/                    TensorBoard events
    RUN/.lock                  held (flock) by the process training in RUN; a second one is refused
    RUN/checkpoints/last.pt    periodic (every train.checkpoint_every iterations) - resume point; it holds
                               the environments' state too (bit-identical resume, both backends)
    RUN/checkpoints/best.pt    best mean of the scenario's primary metric (exploration: targets explored) in an
                               iteration's finished episodes (written
                               together with last.pt, so it never comes from an iteration a resume discards)
    RUN/checkpoints/final.pt   end of training
    RUN/policy.pt              the final actor alone with its config (what to deploy or commit)
    RUN/learning_curve.png     drawn at the end
    RUN/eval.json, RUN/trace.png   when train.final_eval_episodes > 0
    RUN/videos/iter_<k>.mp4        every train.video_every iterations (when > 0)
"""

from __future__ import annotations

import copy
import fcntl
import json
import math
import os
import random
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from mjswarm.config import Config, ConfigError, config_from_dict
from mjswarm.envs import make_env
from mjswarm.envs.core import Observation
from mjswarm.envs.workers import WorkerDied
from mjswarm.heap import release_free_memory
from mjswarm.learn.checkpoint import (
    FORMAT,
    POLICY_FORMAT,
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
    save_policy,
)
from mjswarm.learn.evaluate import evaluate
from mjswarm.learn.metrics import metric_columns, write_rows
from mjswarm.learn.policy import Policy
from mjswarm.learn.ppo import PPO, NonFiniteLossError, resolve_device
from mjswarm.learn.preemption import Preempted, stop_on_signals
from mjswarm.learn.recovery import WorkerRestarts
from mjswarm.learn.runlog import RunLog
from mjswarm.metrics_csv import read_rows
from mjswarm.record.training_video import maybe_record_training_video, prepare_training_video
from mjswarm.scenarios import scenario_type
from mjswarm.typedconfig import to_dict


class TrainingDiverged(RuntimeError):
    """A non-finite loss stopped training; the last good checkpoint is kept."""


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002 - third-party code may use the legacy global RNG
    torch.manual_seed(seed)


def config_yaml(cfg: Config) -> str:
    return yaml.safe_dump(to_dict(cfg), sort_keys=False)


def _drop_discarded_best(best: Path, counters: dict[str, Any]) -> None:
    """A kill between writing best.pt and last.pt leaves a best.pt newer than last.pt: drop it."""
    if not best.is_file():
        return
    try:
        it = load_checkpoint(best)["counters"].get("iteration", 0)
    except CheckpointError:
        it = math.inf
    if it > counters["iteration"]:
        best.unlink()
        counters["best"] = -math.inf
        print(f"note: removed {best}: it came from an iteration after the checkpoint", file=sys.stderr)


class PhysicsUnstable(TrainingDiverged):
    """Too many of an iteration's episodes ended in a physics reset."""


def _check_physics(cfg: Config, env: Any, episodes: list[dict], iteration: int, last: Path) -> None:
    if not episodes or cfg.env.backend != "mujoco":
        return
    limit = cfg.env.mujoco.max_reset_fraction
    resets = sum(e.get("physics_resets", 0) > 0 for e in episodes)
    if resets / len(episodes) > limit:
        reason = next((r for r in getattr(env, "last_unstable_reasons", []) if r), "unknown")
        kept = f"last good checkpoint kept: {last}" if last.exists() else "no checkpoint was written yet"
        raise PhysicsUnstable(
            f"iteration {iteration}: {resets} of {len(episodes)} episodes ended in a physics reset (last reason: "
            f"{reason}), more than env.mujoco.max_reset_fraction={limit}; check env.mujoco (masses, gains, timestep); "
            f"stopping ({kept})"
        )


def train(cfg: Config, run_dir: str | Path, resume: bool = False,
          after_iteration: Callable[[dict[str, Any], Any], None] | None = None) -> dict[str, Any]:
    """Train until ``train.total_samples``; returns the final counters (and eval summary).

    ``after_iteration(counters, env)`` runs after each iteration's row and checkpoint are written (a soak samples
    the processes there); it must not step ``env``.

    The run directory is locked for the whole call: a second process on it gets RunDirError.
    ``resume`` continues from ``checkpoints/last.pt``, or starts the run over when it was killed
    before its first checkpoint; a fresh run into a directory without a checkpoint starts it over too.
    """
    run_dir = Path(run_dir)
    with run_lock(run_dir):
        return _train(cfg, run_dir, resume, after_iteration)


class RunDirError(RuntimeError):
    """A run directory that cannot be used: in use by another process, or holding a run to resume."""


@contextmanager
def run_lock(run_dir: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``run_dir/.lock`` (released by the OS when the process dies)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    fd = os.open(run_dir / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
        os.close(fd)
        raise RunDirError(
            f"{run_dir} is in use by another mjswarm-train (pid {holder}); wait for it to end or stop it, "
            f"then resume with --resume {run_dir}"
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)


EXECUTION_FIELDS = ("env.workers", "env.ray", "env.mujoco.workers")
"""Config fields that say where environments are stepped, not what they are: results are bit-identical."""


def task_changes(cfg: Config, saved_yaml: str) -> list[str]:
    """``env.*`` / ``algo.*`` values of ``cfg`` that differ from the saved config (``'key: old -> new'``); where
    the environments run (``env.ray``, ``env.workers``) is not the task (a pool's saved state names its shards)."""
    saved = config_from_dict(yaml.safe_load(saved_yaml) or {})
    changes: list[str] = []

    def walk(old: Any, new: Any, path: str) -> None:
        if isinstance(old, dict) and isinstance(new, dict):
            for key in dict.fromkeys([*old, *new]):
                walk(old.get(key), new.get(key), f"{path}.{key}")
        elif old != new and path not in EXECUTION_FIELDS:
            changes.append(f"{path}: {old!r} -> {new!r}")

    for section in ("env", "algo"):
        walk(to_dict(getattr(saved, section)), to_dict(getattr(cfg, section)), section)
    return changes


def start_from(learner: PPO, path: str, device: torch.device | str = "cpu") -> None:
    """Fine-tuning (``train.init_from``): the networks of another run's checkpoint - actor, critic and value
    normaliser, or only the actor of a policy file; the optimisers stay fresh."""
    data = load_checkpoint(path, map_location=device, formats=(FORMAT, POLICY_FORMAT))
    try:
        if data["format"] == POLICY_FORMAT:
            learner.actor.load_state_dict(data["actor"])
        else:
            learner.actor.load_state_dict(data["learner"]["actor"])
            learner.critic.load_state_dict(data["learner"]["critic"])
            learner.value_norm.load_state_dict(data["learner"]["value_norm"])
    except (RuntimeError, KeyError, ValueError, TypeError) as exc:
        raise CheckpointError(f"train.init_from: {path} does not fit this run's networks: {exc}") from None


def _train(cfg: Config, run_dir: Path, resume: bool,
           after_iteration: Callable[[dict[str, Any], Any], None] | None) -> dict[str, Any]:
    ckpt_dir = run_dir / "checkpoints"
    last = ckpt_dir / "last.pt"
    metrics_path = run_dir / "metrics.csv"
    torch.set_num_threads(cfg.train.torch_threads)
    seed_everything(cfg.train.seed)
    try:
        device = resolve_device(cfg.train.device)
    except RuntimeError as exc:
        raise ConfigError(str(exc)) from None
    text = config_yaml(cfg)
    scenario = scenario_type(cfg.env.scenario)
    primary, columns = scenario.primary, metric_columns(cfg.env.scenario)
    prepare_training_video(cfg)  # video on: choose the GL backend before mujoco is imported, fail early

    data = None
    if last.is_file():
        if not resume:
            raise RunDirError(f"{run_dir} already holds a run; resume it with --resume {run_dir} or pick another --out")
        data = load_checkpoint(last, map_location=device)
    saved = data["config"] if data is not None else None
    if saved is None and resume and (run_dir / "config.yaml").is_file():
        saved = (run_dir / "config.yaml").read_text()
    if resume and saved is not None:
        changed = task_changes(cfg, saved)
        if changed:
            raise ConfigError(
                f"--resume cannot change the task or the learner ({'; '.join(changed)}); only train.* may change, "
                f"or start a new run with another --out"
            )

    env = make_env(cfg.env)
    learner = PPO(cfg.algo, cfg.env, device, seed=cfg.train.seed)
    counters = {"iteration": 0, "samples": 0, "env_steps": 0, "episodes": 0, "best": -math.inf, "wall_s": 0.0,
                "worker_restarts": 0}
    rows: list[dict[str, str]] = []
    if data is not None:
        try:
            learner.load_state_dict(data["learner"])
        except (RuntimeError, KeyError, ValueError, TypeError, AttributeError) as exc:
            raise CheckpointError(f"{last} does not match the config (algo/env changed?): {exc}") from exc
        counters.update(data["counters"])
        rows = read_rows(metrics_path, counters["iteration"])
        _drop_discarded_best(ckpt_dir / "best.pt", counters)
    else:
        if metrics_path.exists() or (ckpt_dir / "best.pt").exists():
            (ckpt_dir / "best.pt").unlink(missing_ok=True)  # it came from iterations that are discarded now
            print(f"note: {run_dir} was stopped before its first checkpoint; starting it over", file=sys.stderr)
        if cfg.train.init_from is not None:
            start_from(learner, cfg.train.init_from, device)
    (run_dir / "config.yaml").write_text(text)
    write_rows(metrics_path, rows, columns)  # a resumed run drops rows after its checkpoint

    steps = cfg.algo.rollout_steps(cfg.env)
    per_iter = steps * cfg.env.num_envs * cfg.env.num_agents
    total = cfg.train.total_samples
    saved_env = data.get("env") if data is not None else None
    if saved_env is not None and env.resumable:
        try:  # the environments exactly as they were: a bit-identical resume
            env.load_state_dict(saved_env["env"])
            obs = Observation.from_state_dict(saved_env["obs"])
        except (KeyError, ValueError, TypeError, AttributeError) as exc:
            raise CheckpointError(f"{last}: its environment state does not fit this config: {exc}") from exc
    else:
        if data is not None:
            print(f"note: {last} holds no environment state ({cfg.env.backend} backend): the in-progress episodes "
                  "restart, so this resume is not bit-identical to an uninterrupted run", file=sys.stderr)
        # the episodes restart from a seed tied to the iteration
        obs = env.reset(cfg.train.seed + 1_000_003 * counters["iteration"])

    restarts = WorkerRestarts(cfg.train.max_worker_restarts, cfg.train.seed, counters["worker_restarts"])

    def kept() -> str:
        return f"last good checkpoint kept: {last}" if last.exists() else "no checkpoint was written yet"

    def env_state() -> dict[str, Any] | None:
        nonlocal obs
        while True:
            try:
                return {"env": env.state_dict(), "obs": obs.state_dict()} if env.resumable else None
            except WorkerDied as exc:  # the shard starts over; its fresh episodes are what the checkpoint holds
                obs = restarts.recover(env, exc, counters["iteration"], kept())

    best_pending: tuple | None = None  # best.pt is written with last.pt, so it never holds a discarded iteration

    def checkpoint(name: str) -> None:
        nonlocal best_pending
        if best_pending is not None:
            save_checkpoint(ckpt_dir / "best.pt", text, *best_pending)
            best_pending = None
        save_checkpoint(ckpt_dir / name, text, learner.state_dict(), dict(counters), env_state())

    log = RunLog(cfg, run_dir, counters, resume)
    try:
        with stop_on_signals() as stop:
            while counters["samples"] < total:
                if stop:
                    checkpoint("last.pt")
                    raise Preempted(stop.signum, counters["iteration"], str(last))
                learner.set_progress(counters["samples"] / total)
                t0 = time.perf_counter()
                try:
                    buf, obs, episodes = learner.collect(env, obs, steps)
                except WorkerDied as exc:  # the iteration in flight is dropped and collected again
                    obs = restarts.recover(env, exc, counters["iteration"] + 1, kept())
                    continue
                try:
                    stats = learner.update(buf)
                except NonFiniteLossError as exc:
                    at = counters["iteration"] + 1
                    raise TrainingDiverged(f"iteration {at}: {exc}; stopping ({kept()})") from exc
                dt = time.perf_counter() - t0
                counters["iteration"] += 1
                counters["samples"] += per_iter
                counters["env_steps"] += steps * cfg.env.num_envs
                counters["episodes"] += len(episodes)
                counters["wall_s"] += dt
                iteration_restarts = restarts.completed()
                counters["worker_restarts"] = restarts.total

                row = log.iteration(counters, episodes, stats, per_iter, dt, iteration_restarts)
                _check_physics(cfg, env, episodes, counters["iteration"], last)
                if episodes and row[primary] > counters["best"]:
                    counters["best"] = row[primary]
                    best_pending = (copy.deepcopy(learner.state_dict()), dict(counters), env_state())
                if counters["iteration"] % cfg.train.checkpoint_every == 0:
                    checkpoint("last.pt")
                maybe_record_training_video(cfg, run_dir, counters["iteration"],
                                            lambda: Policy(copy.deepcopy(learner.actor), cfg, device))
                release_free_memory()  # glibc keeps freed buffers otherwise: RSS would climb every iteration
                if after_iteration is not None:
                    after_iteration(counters, env)
        # the final checkpoints hold the environment's state, so they are written before it closes
        checkpoint("last.pt")
        save_checkpoint(ckpt_dir / "final.pt", text, learner.state_dict(), dict(counters), env_state())
        save_policy(run_dir / "policy.pt", text, learner.actor.state_dict(), dict(counters))
    finally:
        log.close()
        env.close()

    from mjswarm.record.plots import plot_episode, plot_learning_curve

    plot_learning_curve(metrics_path, run_dir / "learning_curve.png", title=run_dir.name, scenario=scenario.name)
    result: dict[str, Any] = {k: v for k, v in counters.items()}
    if cfg.train.final_eval_episodes > 0:
        policy = Policy(learner.actor, cfg, device)
        ev = evaluate(policy, cfg.env, cfg.train.final_eval_episodes, seed=cfg.train.seed + 10_000)
        summary = ev.summary()
        (run_dir / "eval.json").write_text(json.dumps({"summary": summary, "episodes": ev.records}, indent=1))
        plot_episode(ev.trajectories[0], run_dir / "trace.png")
        result["eval"] = summary
        te = summary[primary]
        print(
            f"final eval ({cfg.train.final_eval_episodes} episodes): {scenario.label(primary)} {te['mean']:.1f} "
            f"+- {te['ci95']:.1f} (95% CI); trace: {run_dir / 'trace.png'}",
            file=sys.stderr,
        )
    return result
