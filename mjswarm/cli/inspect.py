"""``mjswarm-inspect``: run one episode and dump everything that happened, step by step.

    mjswarm-inspect --config FILE [--set key=value ...] --seed S --steps K
                    [--policy random|zero|heuristic|planner|CHECKPOINT] [--backend kinematic|mujoco]
                    --json OUT [--png OUT] [--beams-of ROVER]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from mjswarm.cli.common import add_config_args, check_output, check_seed, run_cli
from mjswarm.config import load_config
from mjswarm.envs import BACKENDS, make_env
from mjswarm.envs.config import EnvConfig
from mjswarm.envs.features import as_seen_by
from mjswarm.learn.named_policy import load_named_policy
from mjswarm.policies import SCRIPTED, bind_env
from mjswarm.record.episode import EpisodeRecord, episode_params, run_episode
from mjswarm.scenarios import scenario_type


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mjswarm-inspect", description=__doc__.split("\n\n")[0])
    add_config_args(p)
    p.add_argument("--seed", type=int, default=0, help="environment (and random policy) seed")
    p.add_argument("--steps", type=int, default=10, help="steps to run (stops early when the episode ends)")
    p.add_argument("--policy", default="random", help=f"{', '.join(SCRIPTED)} or a checkpoint / run directory")
    p.add_argument("--backend", choices=BACKENDS, help="override env.backend")
    p.add_argument("--json", required=True, type=Path, help="where to write the episode record")
    p.add_argument("--png", type=Path, help="draw the final scene with one rover's LIDAR beams")
    p.add_argument("--beams-of", type=int, default=0, help="rover whose beams --png draws")
    return p


INSPECT_PARAMS = ("backend", "rover_radius", "target_radius", "collision_radius", "lidar_beams", "lidar_range",
                  "max_action", "reward_type", "collision_weight")


def inspect_json(rec: EpisodeRecord, cfg: EnvConfig) -> dict:
    """The documented JSON view of a recorded episode (layout, params, reset, steps)."""

    params = episode_params(cfg)

    def remaining(t: int) -> list[int]:
        return np.flatnonzero(rec.alive[t]).tolist()

    resets = rec.physics_reset if rec.physics_reset is not None else np.zeros(rec.steps, dtype=bool)

    return {
        "layout": rec.layout.to_dict(),
        "params": {k: params[k] for k in INSPECT_PARAMS},
        "physics_resets": int(resets.sum()),
        "physics_reset_reasons": list(rec.reset_reasons),
        "reset": {
            "positions": rec.positions[0].tolist(),
            "lidar": rec.lidar[0].tolist(),
            "targets_remaining": remaining(0),
        },
        "steps": [
            {
                "actions": rec.actions[t].tolist(),
                "positions": rec.positions[t + 1].tolist(),
                "lidar": rec.lidar[t + 1].tolist(),
                "targets_remaining": remaining(t + 1),
                "found": rec.found[t].tolist(),
                "collided": rec.collided[t].astype(int).tolist(),
                "rewards": rec.rewards[t].tolist(),
                "terminated": bool(rec.terminated[t]),
                "truncated": bool(rec.truncated[t]),
                "physics_reset": bool(resets[t]),
            }
            for t in range(rec.steps)
        ],
    }


@run_cli
def main() -> int:
    args = build_parser().parse_args()
    check_seed(args.seed)
    check_output(args.json, "--json")
    check_output(args.png, "--png")
    overrides = list(args.overrides) + ["env.num_envs=1"]
    if args.backend:
        overrides.append(f"env.backend={args.backend}")
    cfg = load_config(args.config, overrides)
    if args.steps < 0:
        raise ValueError(f"--steps must be >= 0, got {args.steps}")
    if not 0 <= args.beams_of < cfg.env.num_agents:
        raise ValueError(f"--beams-of must lie in [0, {cfg.env.num_agents - 1}], got {args.beams_of}")
    policy, _ = load_named_policy(args.policy, cfg.env, args.seed)
    # episodes are recorded from host arrays; a device-resident state (env.device) steps as the host state does
    env = make_env(as_seen_by(policy, dataclasses.replace(cfg.env, device="host")), autoreset=False)
    bind_env(policy, env)
    try:
        rec = run_episode(env, lambda obs: policy.act(obs, deterministic=True), args.seed, max_steps=args.steps)
    finally:
        env.close()
    record = inspect_json(rec, cfg.env)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(record))
    if args.png is not None:
        from mjswarm.record.plots import plot_episode

        plot_episode(rec, args.png, beams_of=args.beams_of)
    n = len(record["steps"])
    found = sum(sum(s["found"]) for s in record["steps"])
    if record["physics_resets"]:
        print(f"warning: the physics diverged and was reset at {record['physics_resets']} step(s): "
              f"{record['physics_reset_reasons'][0]}", file=sys.stderr)
    unit = scenario_type(cfg.env.scenario).found_label
    print(f"{n} steps, {found} {unit}; wrote {args.json}" + (f" and {args.png}" if args.png else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
