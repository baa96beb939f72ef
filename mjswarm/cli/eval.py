"""mjswarm-eval: run a policy deterministically and report exploration and collisions.

mjswarm-eval RUN_DIR|CHECKPOINT [--episodes K] [--agents N] [--targets M] [--steps T]
             [--layout fixed|rich] [--seed S] [--backend kinematic|mujoco] [--json OUT] [--trace PNG]
             [--mcap FILE.mcap]
mjswarm-eval random|zero|heuristic|planner [--config FILE|PRESET] [--set KEY=VALUE ...] [the options above]

A trained policy runs in the environment it was trained in (changed by the options); a scripted one
(mjswarm.policies: random, zero, the LIDAR-only heuristic, the privileged planner) in --config's
environment, by default the ``default`` preset's: the thesis task (7 rovers, 140 targets, rich
layouts, mixed reward).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from mjswarm.cli.common import add_set_arg, check_output, check_seed
from mjswarm.config import ConfigError, load_config
from mjswarm.learn.checkpoint import CheckpointError
from mjswarm.learn.evaluate import METRICS, evaluate
from mjswarm.policies import SCRIPTED, load_named_policy

DEFAULT_TASK = "default"
"""The preset whose environment scripted policies are evaluated in when --config is not given."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mjswarm-eval", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("path", help="run directory (final.pt, else best.pt, else last.pt), checkpoint file, or a "
                                f"scripted policy: {', '.join(SCRIPTED)}")
    p.add_argument("--config", help=f"scripted policies: the environment's config file or preset "
                                    f"(default: {DEFAULT_TASK})")
    add_set_arg(p)
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--agents", type=int, help="rovers (default: as trained)")
    p.add_argument("--targets", type=int, help="targets per layout (default: as trained)")
    p.add_argument("--steps", type=int, help="episode length (default: as trained)")
    p.add_argument("--layout", choices=["fixed", "rich"], help="layout mode (default: as trained)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--backend", choices=["kinematic", "mujoco"], help="env.backend (default: as trained)")
    p.add_argument("--json", help="write per-episode records and the summary here")
    p.add_argument("--trace", help="draw the first episode's trajectories to this PNG")
    p.add_argument("--mcap", help="also log --episodes episodes (seeds S, S+1, ...) for Foxglove to this MCAP file")
    return p


def _policy_and_env(args: argparse.Namespace):
    """(policy, env config before the options): a scripted policy in --config's environment, or a trained
    one in its own (where --config / --set do not apply)."""
    if str(args.path) in SCRIPTED:
        env = load_config(args.config or DEFAULT_TASK, args.overrides).env
        return load_named_policy(args.path, env, args.seed)[0], env
    if args.config or args.overrides:
        raise ConfigError("--config/--set apply to scripted policies only: a checkpoint brings its own config")
    policy, cfg = load_named_policy(args.path)
    return policy, cfg.env


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.episodes < 1:
            raise ConfigError(f"--episodes must be >= 1, got {args.episodes}")
        check_seed(args.seed)
        for flag, value in (("--agents", args.agents), ("--steps", args.steps)):
            if value is not None and value < 1:
                raise ConfigError(f"{flag} must be >= 1, got {value}")
        for flag, value in (("--json", args.json), ("--trace", args.trace), ("--mcap", args.mcap)):
            check_output(value, flag)
        policy, env = _policy_and_env(args)
        layout = env.layout
        if args.targets is not None:
            layout = dataclasses.replace(layout, num_targets=args.targets)
        if args.layout is not None:
            layout = dataclasses.replace(layout, mode=args.layout)
        changes = {"layout": layout}
        for key, value in (("num_agents", args.agents), ("max_steps", args.steps), ("backend", args.backend)):
            if value is not None:
                changes[key] = value
        env = dataclasses.replace(env, **changes)
        layout.validate()
        env.validate()
        result = evaluate(policy, env, args.episodes, seed=args.seed, trajectories=args.trace is not None)
    except (ConfigError, CheckpointError, ValueError, FileNotFoundError) as exc:
        print(f"mjswarm-eval: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"mjswarm-eval: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    summary = result.summary()
    print(f"{'episode':>7} " + " ".join(f"{k:>19}" for k in METRICS))
    for r in result.records:
        print(f"{r['episode']:>7} " + " ".join(f"{r[k]:>19.2f}" for k in METRICS))
    print(f"{'mean':>7} " + " ".join(f"{summary[k]['mean']:>19.2f}" for k in METRICS))
    print(f"{'ci95':>7} " + " ".join(f"{summary[k]['ci95']:>19.2f}" for k in METRICS))
    resets = sum(r["physics_resets"] > 0 for r in result.records)
    print(
        f"{env.num_agents} rovers, {args.episodes} episodes, {env.max_steps} steps, layout {env.layout.mode}, "
        f"targets explored {summary['targets_explored']['mean']:.1f} +- {summary['targets_explored']['ci95']:.1f} "
        f"of {summary['total_targets']['mean']:.0f} ({summary['reachable_targets']['mean']:.0f} reachable), "
        f"physics resets {resets}"
    )
    if resets:
        print(f"mjswarm-eval: warning: {resets} of {len(result.records)} episodes ended in a physics reset "
              "(diverged MuJoCo physics; check env.mujoco masses, gains and timestep)", file=sys.stderr)
    if args.json:
        meta = {
            "checkpoint": str(args.path),
            "policy": str(args.path) if str(args.path) in SCRIPTED else "checkpoint",
            "agents": env.num_agents,
            "steps": env.max_steps,
            "layout": env.layout.mode,
            "backend": env.backend,
            "seed": args.seed,
            "episodes": args.episodes,
        }
        Path(args.json).write_text(json.dumps({"meta": meta, "summary": summary, "records": result.records}, indent=1))
    if args.mcap:
        from mjswarm.record.eval_video import record_episodes
        from mjswarm.record.mcap_log import write_episodes_mcap

        write_episodes_mcap(record_episodes(policy, env, args.episodes, seed=args.seed), args.mcap)
        print(f"mcap: {args.mcap}")
    if args.trace:
        from mjswarm.record.plots import plot_trajectories

        plot_trajectories(result.trajectories[0], args.trace)
        print(f"trace: {args.trace}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
