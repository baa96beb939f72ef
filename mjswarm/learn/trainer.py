"""The training loop behind ``mjswarm-train``: iterations, metrics, checkpoints, resume.

Run directory::

    RUN/config.yaml            resolved config (plain YAML; also stored inside every checkpoint)
    RUN/metrics.csv            one row per iteration (columns: metric_columns(env.scenario, the learner's stats))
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
from collections import deque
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
from mjswarm.learn.learners import Learner, learner_type
from mjswarm.learn.metrics import metric_columns, write_rows
from mjswarm.learn.policy import Policy
from mjswarm.learn.ppo import NonFiniteLossError, resolve_device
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
    """Too many of the last finished episodes ended in a physics reset."""


RESET_WINDOW = 20
"""Finished episodes the physics check judges together: an iteration of a slow rung finishes one or two, and one
rover that tips over on rough ground would otherwise read as 100% resets."""
EARLY_EPISODES = 3
"""Before a window is full, this many finished episodes that all reset stop the run (physics broken from the
start)."""


def _check_physics(cfg: Config, env: Any, recent: deque[bool], episodes: list[dict], iteration: int,
                   last: Path) -> None:
    """Add the iteration's finished ``episodes`` to ``recent`` (whether each ended in a physics reset, the last
    ``RESET_WINDOW``) and stop the run when more of them than ``env.mujoco.max_reset_fraction`` reset: judged once
    the window is full, or earlier once ``EARLY_EPISODES`` or more are in it and every one reset."""
    if not episodes or cfg.env.backend != "mujoco":
        return
    limit = cfg.env.mujoco.max_reset_fraction
    recent.extend(e.get("physics_resets", 0) > 0 for e in episodes)
    resets, seen = sum(recent), len(recent)
    judged = seen == recent.maxlen or (seen >= EARLY_EPISODES and resets == seen)
    if not judged or resets / seen <= limit:
        return
    reason = next((r for r in getattr(env, "last_unstable_reasons", []) if r), "unknown")
    kept = f"last good checkpoint kept: {last}" if last.exists() else "no checkpoint was written yet"
    raise PhysicsUnstable(
        f"iteration {iteration}: {resets} of the last {seen} finished episodes ended in a physics reset (last "
        f"reason: {reason}), more than env.mujoco.max_reset_fraction={limit}; check env.mujoco (masses, gains, "
        f"timestep); stopping ({kept})"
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


def start_from(learner: Learner, path: str, device: torch.device | str = "cpu") -> None:
    """Fine-tuning (``train.init_from``): the learner starts from another run's checkpoint or policy file."""
    data = load_checkpoint(path, map_location=device, formats=(FORMAT, POLICY_FORMAT))
    try:
        learner.init_from(data)
    except (RuntimeError, KeyError, ValueError, TypeError) as exc:
        raise CheckpointError(f"train.init_from: {path} does not fit this run's networks: {exc}") from None


def _train(cfg: Config, run_dir: Path, resume: bool,
           after_iteration: Callable[[dict[str, Any], Any], None] | None) -> dict[str, Any]:
    run = TrainingRun(cfg, run_dir, resume)
    try:
        run.loop(after_iteration)
        run.save_final()  # the final checkpoints hold the environment's state, so they come before it closes
    finally:
        run.close()
    return run.finish()


class TrainingRun:
    """One run from its start (fresh, fine-tuned or resumed from ``checkpoints/last.pt``) to its outputs."""

    def __init__(self, cfg: Config, run_dir: Path, resume: bool) -> None:
        self.cfg, self.run_dir = cfg, run_dir
        self.ckpt_dir = run_dir / "checkpoints"
        self.last = self.ckpt_dir / "last.pt"
        self.metrics_path = run_dir / "metrics.csv"
        torch.set_num_threads(cfg.train.torch_threads)
        seed_everything(cfg.train.seed)
        try:
            on_device = cfg.env.device != "host" and cfg.train.device == "auto"  # auto: beside the env's state
            self.device = resolve_device(cfg.env.device if on_device else cfg.train.device)
        except RuntimeError as exc:
            raise ConfigError(str(exc)) from None
        self.text = config_yaml(cfg)
        self.scenario = scenario_type(cfg.env.scenario)
        kind = learner_type(cfg.algo.name)
        prepare_training_video(cfg)  # video on: choose the GL backend before mujoco is imported, fail early

        data = self._saved_run(resume)
        self.env = make_env(cfg.env)
        self.learner: Learner = kind(cfg.algo, cfg.env, self.device, seed=cfg.train.seed)
        self.counters: dict[str, Any] = {"iteration": 0, "samples": 0, "env_steps": 0, "episodes": 0,
                                         "best": -math.inf, "wall_s": 0.0, "worker_restarts": 0}
        rows = self._restore(data) if data is not None else self._start_fresh()
        (run_dir / "config.yaml").write_text(self.text)
        write_rows(self.metrics_path, rows, metric_columns(cfg.env.scenario, kind.update_stats))  # drops later rows
        self.obs = self._restore_env(data)
        self.restarts = WorkerRestarts(cfg.train.max_worker_restarts, cfg.train.seed, self.counters["worker_restarts"])
        self.best_pending: tuple | None = None  # best.pt is written with last.pt: never from a discarded iteration
        self.recent_resets: deque[bool] = deque(maxlen=RESET_WINDOW)
        """Whether each of the last finished episodes ended in a physics reset (``_check_physics``; a resumed run
        starts it empty: it only decides when to stop)."""
        self.log = RunLog(cfg, run_dir, self.counters, resume, kind.update_stats)

    # ------------------------------------------------------------------ start
    def _saved_run(self, resume: bool) -> dict[str, Any] | None:
        """The checkpoint to resume (None: a fresh start); refuses a resume that would change the task."""
        data = None
        if self.last.is_file():
            if not resume:
                raise RunDirError(f"{self.run_dir} already holds a run; resume it with --resume {self.run_dir} or "
                                  "pick another --out")
            data = load_checkpoint(self.last, map_location=self.device)
        saved = data["config"] if data is not None else None
        if saved is None and resume and (self.run_dir / "config.yaml").is_file():
            saved = (self.run_dir / "config.yaml").read_text()
        if resume and saved is not None:
            changed = task_changes(self.cfg, saved)
            if changed:
                raise ConfigError(
                    f"--resume cannot change the task or the learner ({'; '.join(changed)}); only train.* may "
                    f"change, or start a new run with another --out"
                )
        return data

    def _restore(self, data: dict[str, Any]) -> list[dict[str, str]]:
        try:
            self.learner.load_state_dict(data["learner"])
        except (RuntimeError, KeyError, ValueError, TypeError, AttributeError) as exc:
            raise CheckpointError(f"{self.last} does not match the config (algo/env changed?): {exc}") from exc
        self.counters.update(data["counters"])
        rows = read_rows(self.metrics_path, self.counters["iteration"])
        _drop_discarded_best(self.ckpt_dir / "best.pt", self.counters)
        return rows

    def _start_fresh(self) -> list[dict[str, str]]:
        if self.metrics_path.exists() or (self.ckpt_dir / "best.pt").exists():
            (self.ckpt_dir / "best.pt").unlink(missing_ok=True)  # it came from iterations that are discarded now
            print(f"note: {self.run_dir} was stopped before its first checkpoint; starting it over", file=sys.stderr)
        if self.cfg.train.init_from is not None:
            start_from(self.learner, self.cfg.train.init_from, self.device)
        return []

    def _restore_env(self, data: dict[str, Any] | None) -> Observation:
        saved_env = data.get("env") if data is not None else None
        if saved_env is not None and self.env.resumable:
            try:  # the environments exactly as they were: a bit-identical resume
                self.env.load_state_dict(saved_env["env"])
                return Observation.from_state_dict(saved_env["obs"])
            except (KeyError, ValueError, TypeError, AttributeError) as exc:
                raise CheckpointError(f"{self.last}: its environment state does not fit this config: {exc}") from exc
        if data is not None:
            print(f"note: {self.last} holds no environment state ({self.cfg.env.backend} backend): the in-progress "
                  "episodes restart, so this resume is not bit-identical to an uninterrupted run", file=sys.stderr)
        # the episodes restart from a seed tied to the iteration
        return self.env.reset(self.cfg.train.seed + 1_000_003 * self.counters["iteration"])

    # ------------------------------------------------------------------ checkpoints
    def kept(self) -> str:
        return f"last good checkpoint kept: {self.last}" if self.last.exists() else "no checkpoint was written yet"

    def env_state(self) -> dict[str, Any] | None:
        while True:
            try:
                return {"env": self.env.state_dict(), "obs": self.obs.state_dict()} if self.env.resumable else None
            except WorkerDied as exc:  # the shard starts over; its fresh episodes are what the checkpoint holds
                self.obs = self.restarts.recover(self.env, exc, self.counters["iteration"], self.kept())

    def checkpoint(self, name: str) -> None:
        if self.best_pending is not None:
            save_checkpoint(self.ckpt_dir / "best.pt", self.text, *self.best_pending)
            self.best_pending = None
        save_checkpoint(self.ckpt_dir / name, self.text, self.learner.state_dict(), dict(self.counters),
                        self.env_state())

    def policy(self, copy_actor: bool = False) -> Policy:
        """The learner's current actor as a deployable policy (a copy, for use while training goes on)."""
        actor = copy.deepcopy(self.learner.actor) if copy_actor else self.learner.actor
        return Policy(actor, self.cfg, self.device)

    # ------------------------------------------------------------------ loop
    def loop(self, after_iteration: Callable[[dict[str, Any], Any], None] | None) -> None:
        """Iterations until ``train.total_samples``; a signal ends the loop with a checkpoint (Preempted)."""
        cfg, counters, learner = self.cfg, self.counters, self.learner
        steps = cfg.algo.rollout_steps(cfg.env)
        per_iter = steps * cfg.env.num_envs * cfg.env.num_agents
        total = cfg.train.total_samples
        with stop_on_signals() as stop:
            while counters["samples"] < total:
                if stop:
                    self.checkpoint("last.pt")
                    raise Preempted(stop.signum, counters["iteration"], str(self.last))
                learner.set_progress(counters["samples"] / total)
                t0 = time.perf_counter()
                try:
                    batch, self.obs, episodes = learner.collect(self.env, self.obs, steps)
                except WorkerDied as exc:  # the iteration in flight is dropped and collected again
                    self.obs = self.restarts.recover(self.env, exc, counters["iteration"] + 1, self.kept())
                    continue
                try:
                    stats = learner.update(batch)
                except NonFiniteLossError as exc:
                    at = counters["iteration"] + 1
                    raise TrainingDiverged(f"iteration {at}: {exc}; stopping ({self.kept()})") from exc
                dt = time.perf_counter() - t0
                counters["iteration"] += 1
                counters["samples"] += per_iter
                counters["env_steps"] += steps * cfg.env.num_envs
                counters["episodes"] += len(episodes)
                counters["wall_s"] += dt
                iteration_restarts = self.restarts.completed()
                counters["worker_restarts"] = self.restarts.total
                self._after(episodes, stats, per_iter, dt, iteration_restarts)
                if after_iteration is not None:
                    after_iteration(counters, self.env)

    def _after(self, episodes: list[dict], stats: dict[str, float], per_iter: int, dt: float,
               iteration_restarts: int) -> None:
        """An iteration's row, physics check, best and periodic checkpoints, video and memory release."""
        cfg, counters = self.cfg, self.counters
        row = self.log.iteration(counters, episodes, stats, per_iter, dt, iteration_restarts)
        _check_physics(cfg, self.env, self.recent_resets, episodes, counters["iteration"], self.last)
        if episodes and row[self.scenario.primary] > counters["best"]:
            counters["best"] = row[self.scenario.primary]
            self.best_pending = (copy.deepcopy(self.learner.state_dict()), dict(counters), self.env_state())
        if counters["iteration"] % cfg.train.checkpoint_every == 0:
            self.checkpoint("last.pt")
        maybe_record_training_video(cfg, self.run_dir, counters["iteration"], lambda: self.policy(copy_actor=True))
        release_free_memory()  # glibc keeps freed buffers otherwise: RSS would climb every iteration

    # ------------------------------------------------------------------ finish
    def save_final(self) -> None:
        self.checkpoint("last.pt")
        save_checkpoint(self.ckpt_dir / "final.pt", self.text, self.learner.state_dict(), dict(self.counters),
                        self.env_state())
        save_policy(self.run_dir / "policy.pt", self.text, self.learner.actor.state_dict(), dict(self.counters))

    def close(self) -> None:
        self.log.close()
        self.env.close()

    def finish(self) -> dict[str, Any]:
        """The learning curve and, when ``train.final_eval_episodes`` > 0, the final evaluation; the counters."""
        from mjswarm.record.plots import plot_episode, plot_learning_curve

        cfg, run_dir, primary = self.cfg, self.run_dir, self.scenario.primary
        plot_learning_curve(self.metrics_path, run_dir / "learning_curve.png", title=run_dir.name,
                            scenario=self.scenario.name)
        result: dict[str, Any] = dict(self.counters)
        if cfg.train.final_eval_episodes > 0:
            ev = evaluate(self.policy(), cfg.env, cfg.train.final_eval_episodes, seed=cfg.train.seed + 10_000)
            summary = ev.summary()
            (run_dir / "eval.json").write_text(json.dumps({"summary": summary, "episodes": ev.records}, indent=1))
            plot_episode(ev.trajectories[0], run_dir / "trace.png")
            result["eval"] = summary
            te = summary[primary]
            print(
                f"final eval ({cfg.train.final_eval_episodes} episodes): {self.scenario.label(primary)} "
                f"{te['mean']:.1f} +- {te['ci95']:.1f} (95% CI); trace: {run_dir / 'trace.png'}",
                file=sys.stderr,
            )
        return result
