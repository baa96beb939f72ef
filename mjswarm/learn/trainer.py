"""The training loop behind ``mjswarm-train``: iterations, metrics, checkpoints, resume.

Run directory::

    RUN/config.yaml            resolved config (plain YAML; also stored inside every checkpoint)
    RUN/metrics.csv            one row per iteration (columns: METRIC_COLUMNS)
    RUN/tb/                    TensorBoard events
    RUN/checkpoints/last.pt    periodic (every train.checkpoint_every iterations) - resume point
    RUN/checkpoints/best.pt    best mean targets explored in an iteration's finished episodes
    RUN/checkpoints/final.pt   end of training
    RUN/policy.pt              the final actor alone with its config (what to deploy or commit)
    RUN/learning_curve.png     drawn at the end
    RUN/eval.json, RUN/trace.png   when train.final_eval_episodes > 0
    RUN/videos/iter_<k>.mp4        every train.video_every iterations (when > 0)
"""

from __future__ import annotations

import copy
import csv
import json
import math
import random
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from mjswarm.config import Config
from mjswarm.envs import make_env
from mjswarm.learn.checkpoint import CheckpointError, load_checkpoint, save_checkpoint, save_policy
from mjswarm.learn.evaluate import evaluate
from mjswarm.learn.policy import Policy
from mjswarm.learn.ppo import PPO, NonFiniteLossError, resolve_device
from mjswarm.record.training_video import maybe_record_training_video, prepare_training_video
from mjswarm.typedconfig import to_dict

UPDATE_STATS = ("actor_loss", "critic_loss", "approx_kl", "clip_frac", "explained_variance", "action_std", "actor_lr")
"""What ``PPO.update`` reports that metrics.csv keeps."""

METRIC_COLUMNS = (
    "iteration",
    "samples",
    "env_steps",
    "episodes",
    "return",
    "targets_explored",
    "agent_collisions",
    "obstacle_collisions",
    "episode_length",
    *UPDATE_STATS,
    "samples_per_s",
    "iter_s",
    "wall_s",
)


class TrainingDiverged(RuntimeError):
    """A non-finite loss stopped training; the last good checkpoint is kept."""


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002 - third-party code may use the legacy global RNG
    torch.manual_seed(seed)


def config_yaml(cfg: Config) -> str:
    return yaml.safe_dump(to_dict(cfg), sort_keys=False)


def _read_rows(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def train(cfg: Config, run_dir: str | Path, resume: bool = False) -> dict[str, Any]:
    """Train until ``train.total_samples``; returns the final counters (and eval summary)."""
    run_dir = Path(run_dir)
    ckpt_dir = run_dir / "checkpoints"
    torch.set_num_threads(cfg.train.torch_threads)
    seed_everything(cfg.train.seed)
    device = resolve_device(cfg.train.device)
    text = config_yaml(cfg)
    prepare_training_video(cfg)  # video on: choose the GL backend before mujoco is imported, fail early

    env = make_env(cfg.env)
    learner = PPO(cfg.algo, cfg.env, device, seed=cfg.train.seed)
    counters = {"iteration": 0, "samples": 0, "env_steps": 0, "episodes": 0, "best": -math.inf, "wall_s": 0.0}
    metrics_path = run_dir / "metrics.csv"
    if resume:
        data = load_checkpoint(ckpt_dir / "last.pt", map_location=device)
        try:
            learner.load_state_dict(data["learner"])
        except (RuntimeError, KeyError, ValueError) as exc:
            raise CheckpointError(
                f"{ckpt_dir / 'last.pt'} does not match the config (algo/env changed?): {exc}"
            ) from exc
        counters.update(data["counters"])
        rows = [r for r in _read_rows(metrics_path) if int(r["iteration"]) <= counters["iteration"]]
    else:
        if metrics_path.exists():
            raise FileExistsError(
                f"{run_dir} already holds a run; resume it with --resume {run_dir} or pick another --out"
            )
        rows = []
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(text)
    with open(metrics_path, "w", newline="") as f:  # rewritten: a resumed run drops rows after its checkpoint
        writer = csv.DictWriter(f, fieldnames=METRIC_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)

    writer_tb = None
    if cfg.train.tensorboard:
        from torch.utils.tensorboard import SummaryWriter

        writer_tb = SummaryWriter(str(run_dir / "tb"), purge_step=counters["iteration"] + 1 if resume else None)

    steps = cfg.algo.rollout_steps(cfg.env)
    per_iter = steps * cfg.env.num_envs * cfg.env.num_agents
    total = cfg.train.total_samples
    # a resumed run restarts its in-progress episodes from a seed tied to the iteration
    obs = env.reset(cfg.train.seed + 1_000_003 * counters["iteration"])

    def checkpoint(name: str) -> None:
        save_checkpoint(ckpt_dir / name, text, learner.state_dict(), dict(counters))

    bar = None
    if cfg.train.progress:
        from tqdm import tqdm

        bar = tqdm(
            total=total,
            initial=min(counters["samples"], total),
            unit="sample",
            unit_scale=True,
            dynamic_ncols=True,
            desc=run_dir.name,
        )
    try:
        while counters["samples"] < total:
            learner.set_progress(counters["samples"] / total)
            t0 = time.perf_counter()
            buf, obs, episodes = learner.collect(env, obs, steps)
            try:
                stats = learner.update(buf)
            except NonFiniteLossError as exc:
                last = ckpt_dir / "last.pt"
                kept = f"last good checkpoint kept: {last}" if last.exists() else "no checkpoint was written yet"
                raise TrainingDiverged(f"iteration {counters['iteration'] + 1}: {exc}; stopping ({kept})") from exc
            dt = time.perf_counter() - t0
            counters["iteration"] += 1
            counters["samples"] += per_iter
            counters["env_steps"] += steps * cfg.env.num_envs
            counters["episodes"] += len(episodes)
            counters["wall_s"] += dt

            def ep_mean(key: str, episodes: list[dict] = episodes) -> float:
                return float(np.mean([e[key] for e in episodes])) if episodes else float("nan")

            row = {
                "iteration": counters["iteration"],
                "samples": counters["samples"],
                "env_steps": counters["env_steps"],
                "episodes": counters["episodes"],
                "return": ep_mean("return"),
                "targets_explored": ep_mean("targets_explored"),
                "agent_collisions": ep_mean("agent_collisions"),
                "obstacle_collisions": ep_mean("obstacle_collisions"),
                "episode_length": ep_mean("length"),
                **{k: stats[k] for k in UPDATE_STATS},
                "samples_per_s": per_iter / dt,
                "iter_s": dt,
                "wall_s": counters["wall_s"],
            }
            with open(metrics_path, "a", newline="") as f:
                csv.DictWriter(f, fieldnames=METRIC_COLUMNS).writerow({k: _fmt(v) for k, v in row.items()})
            if writer_tb is not None and counters["iteration"] % cfg.train.log_every == 0:
                for k, v in row.items():
                    if k != "iteration" and isinstance(v, float) and math.isfinite(v):
                        writer_tb.add_scalar(f"train/{k}", v, counters["iteration"])
                writer_tb.flush()
            if episodes and row["targets_explored"] > counters["best"]:
                counters["best"] = row["targets_explored"]
                checkpoint("best.pt")
            if counters["iteration"] % cfg.train.checkpoint_every == 0:
                checkpoint("last.pt")
            maybe_record_training_video(cfg, run_dir, counters["iteration"],
                                        lambda: Policy(copy.deepcopy(learner.actor), cfg, device))
            if bar is not None:
                bar.update(min(per_iter, total - bar.n))
                bar.set_postfix(
                    it=counters["iteration"],
                    targets=f"{row['targets_explored']:.1f}",
                    ret=f"{row['return']:.1f}",
                    kl=f"{stats['approx_kl']:.4f}",
                    ev=f"{stats['explained_variance']:.2f}",
                    sps=f"{row['samples_per_s']:.0f}",
                )
    finally:
        if bar is not None:
            bar.close()
        if writer_tb is not None:
            writer_tb.close()
        env.close()

    checkpoint("last.pt")
    checkpoint("final.pt")
    save_policy(run_dir / "policy.pt", text, learner.actor.state_dict(), dict(counters))
    from mjswarm.record.plots import plot_learning_curve, plot_trajectories

    plot_learning_curve(metrics_path, run_dir / "learning_curve.png", title=run_dir.name)
    result: dict[str, Any] = {k: v for k, v in counters.items()}
    if cfg.train.final_eval_episodes > 0:
        policy = Policy(learner.actor, cfg, device)
        ev = evaluate(policy, cfg.env, cfg.train.final_eval_episodes, seed=cfg.train.seed + 10_000)
        summary = ev.summary()
        (run_dir / "eval.json").write_text(json.dumps({"summary": summary, "episodes": ev.records}, indent=1))
        plot_trajectories(ev.trajectories[0], run_dir / "trace.png")
        result["eval"] = summary
        te = summary["targets_explored"]
        print(
            f"final eval ({cfg.train.final_eval_episodes} episodes): targets explored {te['mean']:.1f} "
            f"+- {te['ci95']:.1f} (95% CI); trace: {run_dir / 'trace.png'}",
            file=sys.stderr,
        )
    return result
