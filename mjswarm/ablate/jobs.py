"""What one cell does, in whichever process runs it: train a policy or evaluate one.

``run_cell`` never raises: a failure becomes a record with status ``failed``, the error and
its traceback, so the grid goes on. Checkpoints go to ``OUT/runs/<cell id>/``; the record
(returned to the driver, which writes it) names them relative to ``OUT``.
"""

from __future__ import annotations

import math
import os
import platform
import shutil
import time
import traceback
from pathlib import Path
from typing import Any

from mjswarm.ablate.cells import Cell
from mjswarm.scenarios import scenario_type


def train_summary(primary: str) -> tuple[str, ...]:
    """metrics.csv columns a training record averages over its last tenth (``primary``: the scenario's metric)."""
    return ("return", primary, "agent_collisions", "obstacle_collisions", "episode_length")


def run_cell(cell_data: dict[str, Any], out_dir: str, threads: int, checkpoint: str | None = None) -> dict[str, Any]:
    """Run one cell; ``checkpoint`` (relative to ``out_dir``) is the policy an evaluation runs, or the training a
    fine-tuning starts from."""
    cell = Cell.from_dict(cell_data)
    record: dict[str, Any] = {
        "id": cell.id, "kind": cell.kind, "labels": cell.labels, "digest": cell.digest, "depends": cell.depends,
        "host": platform.node(), "pid": os.getpid(), "started": time.time(),
    }
    t0 = time.perf_counter()
    try:
        import torch

        torch.set_num_threads(threads)
        if cell.kind == "train":
            record["result"] = _train(cell, Path(out_dir), threads, checkpoint)
        else:
            if checkpoint is None:
                raise ValueError(f"evaluation {cell.id} got no checkpoint from {cell.depends}")
            record["result"] = _evaluate(cell, Path(out_dir) / checkpoint)
        record["status"] = "ok"
    except BaseException as exc:  # noqa: BLE001 - a cell's failure is data, the grid goes on
        if isinstance(exc, KeyboardInterrupt):
            raise
        from mjswarm.learn.preemption import Preempted

        if isinstance(exc, Preempted):  # the grid is stopping: the training's checkpoint is written
            record["status"] = "preempted"
            record["error"] = str(exc)
            record["wall_s"] = time.perf_counter() - t0
            return record
        record["status"] = "failed"
        record["error"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc()
    record["wall_s"] = time.perf_counter() - t0
    return record


def _train(cell: Cell, out: Path, threads: int, init_from: str | None = None) -> dict[str, Any]:
    from mjswarm.config import config_from_dict
    from mjswarm.learn.trainer import train
    from mjswarm.metrics_csv import read_rows

    cfg = config_from_dict(cell.config)
    cfg.train.torch_threads = threads
    cfg.train.progress = False
    cfg.train.tensorboard = False
    cfg.train.final_eval_episodes = 0
    if init_from is not None:
        cfg.train.init_from = str(out / init_from)
    rel = Path("runs") / cell.id
    run_dir = out / rel
    stamp = run_dir / "digest.txt"
    resume = (run_dir / "checkpoints" / "last.pt").is_file() and stamp.is_file() and stamp.read_text() == cell.digest
    if run_dir.exists() and not resume:
        shutil.rmtree(run_dir)  # a partial run of an older or interrupted cell
    run_dir.mkdir(parents=True, exist_ok=True)
    stamp.write_text(cell.digest)
    counters = train(cfg, run_dir, resume=resume)
    primary = scenario_type(cfg.env.scenario).primary
    rows = read_rows(run_dir / "metrics.csv")
    tail = rows[-max(1, len(rows) // 10):]
    summary = {}
    for key in train_summary(primary):
        vals = [float(r[key]) for r in tail if r.get(key) not in (None, "")]
        vals = [v for v in vals if math.isfinite(v)]
        summary[key] = sum(vals) / len(vals) if vals else float("nan")
    return {
        "checkpoint": str(rel / "checkpoints" / "final.pt"),
        "resumed": resume,
        "iterations": int(counters["iteration"]),
        "samples": int(counters["samples"]),
        "episodes": int(counters["episodes"]),
        "train_wall_s": float(counters["wall_s"]),
        "final": summary,
        "curve": [{k: r[k] for k in ("iteration", "samples", "return", primary, "wall_s")} for r in rows],
    }


def _evaluate(cell: Cell, checkpoint: Path) -> dict[str, Any]:
    from mjswarm.envs.config import EnvConfig
    from mjswarm.learn.evaluate import evaluate
    from mjswarm.learn.policy import load_policy
    from mjswarm.typedconfig import from_dict, validate_tree

    env_cfg = from_dict(EnvConfig, cell.config["env"], "env")
    validate_tree(env_cfg)
    policy = load_policy(checkpoint)
    t0 = time.perf_counter()
    result = evaluate(policy, env_cfg, cell.episodes, seed=cell.eval_seed, deterministic=True,
                      batch=env_cfg.num_envs, trajectories=False)
    episodes = result.records
    steps = sum(e["length"] for e in episodes)
    return {"episodes": episodes, "env_steps": steps, "steps_per_s": steps / max(time.perf_counter() - t0, 1e-9)}
