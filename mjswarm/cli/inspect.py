"""``mjswarm-inspect``: run one episode and dump everything that happened, step by step.

    mjswarm-inspect --config FILE [--set key=value ...] --seed S --steps K
                    [--policy random|zero|CHECKPOINT] [--backend kinematic|mujoco]
                    --json OUT [--png OUT] [--beams-of ROVER]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from mjswarm.cli.common import add_config_args, run_cli
from mjswarm.config import load_config
from mjswarm.envs import make_env
from mjswarm.envs.core import SwarmEnv


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mjswarm-inspect", description=__doc__.split("\n\n")[0])
    add_config_args(p)
    p.add_argument("--seed", type=int, default=0, help="environment (and random policy) seed")
    p.add_argument("--steps", type=int, default=10, help="steps to run (stops early when the episode ends)")
    p.add_argument("--policy", default="random", help="random, zero, or a checkpoint / run directory")
    p.add_argument("--backend", choices=["kinematic", "mujoco"], help="override env.backend")
    p.add_argument("--json", required=True, type=Path, help="where to write the episode record")
    p.add_argument("--png", type=Path, help="draw the final scene with one rover's LIDAR beams")
    p.add_argument("--beams-of", type=int, default=0, help="rover whose beams --png draws")
    return p


def _actor(name: str, env: SwarmEnv, seed: int):
    """Callable obs -> actions [1, N, 2] for the named policy."""
    shape = (1, env.num_agents, 2)
    if name == "zero":
        return lambda obs: np.zeros(shape)
    if name == "random":
        rng = np.random.default_rng(seed)
        return lambda obs: rng.uniform(-env.cfg.max_action, env.cfg.max_action, shape)
    from mjswarm.learn.policy import load_policy  # the learner is only needed for checkpoints

    policy = load_policy(name)
    return lambda obs: policy.act(obs, deterministic=True)


def _alive(env: SwarmEnv) -> list[int]:
    return np.flatnonzero(env.targets_alive[0] & env.targets_valid[0]).tolist()


def record_episode(env: SwarmEnv, act, seed: int, steps: int) -> dict:
    """Reset with ``seed``, run up to ``steps`` steps and return the JSON-ready record."""
    obs = env.reset(seed)
    cfg = env.cfg
    layout = env.layouts[0]
    record = {
        "layout": {
            "map_size": list(layout.map_size),
            "agents": layout.agents.tolist(),
            "targets": layout.targets.tolist(),
            "obstacles": layout.obstacles.tolist(),
        },
        "params": {
            "backend": cfg.backend,
            "rover_radius": cfg.rover_radius,
            "target_radius": cfg.target_radius,
            "collision_radius": cfg.collision_radius,
            "lidar_beams": cfg.lidar_beams,
            "lidar_range": cfg.lidar_range,
            "max_action": cfg.max_action,
            "reward_type": cfg.reward_type,
            "collision_weight": cfg.collision_weight,
        },
        "reset": {
            "positions": obs.positions[0].tolist(),
            "lidar": obs.lidar[0].tolist(),
            "targets_remaining": _alive(env),
        },
        "steps": [],
    }
    for _ in range(steps):
        actions = np.asarray(act(obs), dtype=np.float64)
        result = env.step(actions)
        obs = result.obs
        record["steps"].append({
            "actions": actions[0].tolist(),
            "positions": obs.positions[0].tolist(),
            "lidar": obs.lidar[0].tolist(),
            "targets_remaining": _alive(env),
            "found": result.info["found"][0].tolist(),
            "collided": result.info["collided"][0].astype(int).tolist(),
            "rewards": result.rewards[0].tolist(),
            "terminated": bool(result.terminated[0]),
            "truncated": bool(result.truncated[0]),
        })
        if result.done[0]:
            break
    return record


@run_cli
def main() -> int:
    args = build_parser().parse_args()
    overrides = list(args.overrides) + ["env.num_envs=1"]
    if args.backend:
        overrides.append(f"env.backend={args.backend}")
    cfg = load_config(args.config, overrides)
    if args.steps < 0:
        raise ValueError(f"--steps must be >= 0, got {args.steps}")
    if not 0 <= args.beams_of < cfg.env.num_agents:
        raise ValueError(f"--beams-of must lie in [0, {cfg.env.num_agents - 1}], got {args.beams_of}")
    env = make_env(cfg.env, autoreset=False)
    try:
        record = record_episode(env, _actor(args.policy, env, args.seed), args.seed, args.steps)
    finally:
        env.close()
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(record))
    if args.png is not None:
        from mjswarm.record.plots import draw_lidar_scene

        draw_lidar_scene(record, args.beams_of, args.png)
    n = len(record["steps"])
    found = sum(sum(s["found"]) for s in record["steps"])
    print(f"{n} steps, {found} targets found; wrote {args.json}" + (f" and {args.png}" if args.png else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
