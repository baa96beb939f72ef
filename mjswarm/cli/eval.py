"""mjswarm-eval: run a policy deterministically and report exploration and collisions.

mjswarm-eval RUN_DIR|CHECKPOINT [--episodes K] [--agents N] [--targets M] [--steps T]
             [--layout fixed|rich] [--seed S] [--backend kinematic|mujoco] [--json OUT] [--trace PNG]
             [--mcap FILE.mcap]
mjswarm-eval random|zero|heuristic|planner [--config FILE|PRESET] [--set KEY=VALUE ...] [the options above]
mjswarm-eval RUN_DIR|CHECKPOINT|random|... --task NAME [the options above]

A trained policy runs in the environment it was trained in (changed by the options); a scripted one
(mjswarm.policies: random, zero, the LIDAR-only heuristic, the privileged planner) in --config's
environment, by default the ``default`` preset's: the thesis task (7 rovers, 140 targets, rich
layouts, mixed reward).

--task NAME (mjswarm-tasks lists them) runs any policy in the task's environment by the task's protocol: its
episodes, evaluation seed and step budget; the scalability task evaluates every rover count of its protocol.
The options above still override it (the JSON's meta lists what was changed).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from mjswarm.cli.common import add_set_arg, check_output, check_seed
from mjswarm.config import ConfigError, load_config
from mjswarm.envs import BACKENDS
from mjswarm.learn.checkpoint import CheckpointError
from mjswarm.learn.evaluate import eval_metrics, evaluate
from mjswarm.learn.named_policy import load_named_policy
from mjswarm.policies import SCRIPTED
from mjswarm.scenarios import scenario_type
from mjswarm.tasks import BASE_PRESET, MAX_EVAL_EPISODES, Task, check_policy_fits, get_task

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
    p.add_argument("--task", help="a named task (mjswarm-tasks): its environment and protocol")
    p.add_argument("--episodes", type=int, help="episodes (default: the task's, else 10)")
    p.add_argument("--agents", type=int, help="rovers (default: as trained)")
    p.add_argument("--targets", type=int, help="targets per layout (default: as trained)")
    p.add_argument("--steps", type=int, help="episode length (default: as trained)")
    p.add_argument("--layout", choices=["fixed", "rich"], help="layout mode (default: as trained)")
    p.add_argument("--seed", type=int, help="evaluation seed (default: the task's, else 0)")
    p.add_argument("--backend", choices=BACKENDS, help="env.backend (default: as trained)")
    p.add_argument("--json", help="write per-episode records and the summary here")
    p.add_argument("--trace", help="draw the first episode's trajectories to this PNG")
    p.add_argument("--mcap", help="also log --episodes episodes (seeds S, S+1, ...) for Foxglove to this MCAP file")
    return p


def _policy_and_env(args: argparse.Namespace, task: Task | None, seed: int):
    """(policy, env config before the options): a scripted policy (seeded with the evaluation seed) in --config's
    (or the task's) environment, or a trained one in its own or the task's (where --config / --set do not apply)."""
    if task is not None and args.config:
        raise ConfigError("--task brings its environment: drop --config (the options override the task's settings)")
    if str(args.path) in SCRIPTED:
        env = task.config(BASE_PRESET, args.overrides).env if task else load_config(
            args.config or DEFAULT_TASK, args.overrides).env
        return load_named_policy(args.path, env, seed)[0], env
    if args.config or args.overrides:
        raise ConfigError("--config/--set apply to scripted policies only: a checkpoint brings its own config")
    policy, cfg = load_named_policy(args.path)
    if task is None:
        return policy, cfg.env
    env = task.env_config()
    check_policy_fits(policy, env)
    try:
        task.check_train_seed(cfg.train.seed)
    except ConfigError as exc:
        print(f"mjswarm-eval: warning: {exc}", file=sys.stderr)
    return policy, env


def _changes(args: argparse.Namespace, task: Task | None) -> list[str]:
    """The options that depart from the task's protocol and settings (listed in the JSON's meta)."""
    if task is None:
        return []
    flags = {"--episodes": args.episodes, "--seed": args.seed, "--agents": args.agents, "--targets": args.targets,
             "--steps": args.steps, "--layout": args.layout, "--backend": args.backend}
    return [f"{k} {v}" for k, v in flags.items() if v is not None] + [f"--set {o}" for o in args.overrides]


def _print_table(result, summary: dict) -> None:
    metrics = eval_metrics(result.scenario)  # the scenario's primary metric first
    print(f"{'episode':>7} " + " ".join(f"{k:>19}" for k in metrics))
    for r in result.records:
        print(f"{r['episode']:>7} " + " ".join(f"{r[k]:>19.2f}" for k in metrics))
    print(f"{'mean':>7} " + " ".join(f"{summary[k]['mean']:>19.2f}" for k in metrics))
    print(f"{'ci95':>7} " + " ".join(f"{summary[k]['ci95']:>19.2f}" for k in metrics))


def _summary_line(env, episodes: int, summary: dict, resets: int) -> str:
    head = f"{env.num_agents} rovers, {episodes} episodes, {env.max_steps} steps, layout {env.layout.mode}, "
    primary = scenario_type(env.scenario).primary
    if primary == "targets_explored":
        head += (f"targets explored {summary['targets_explored']['mean']:.1f} +- "
                 f"{summary['targets_explored']['ci95']:.1f} of {summary['total_targets']['mean']:.0f} "
                 f"({summary['reachable_targets']['mean']:.0f} reachable), ")
    else:
        label = scenario_type(env.scenario).label(primary)
        head += f"{label} {summary[primary]['mean']:.1f} +- {summary[primary]['ci95']:.1f}, "
    return head + f"physics resets {resets}"


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        task = get_task(args.task) if args.task else None
        protocol = task.protocol if task else None
        episodes = args.episodes if args.episodes is not None else (protocol.episodes if protocol else 10)
        seed = args.seed if args.seed is not None else (protocol.seed if protocol else 0)
        if episodes < 1:
            raise ConfigError(f"--episodes must be >= 1, got {episodes}")
        if task is not None and episodes > MAX_EVAL_EPISODES:
            raise ConfigError(f"--episodes: task {task.name!r}'s held-out seeds cover {MAX_EVAL_EPISODES} episodes, "
                              f"got {episodes}")
        check_seed(seed)
        for flag, value in (("--agents", args.agents), ("--steps", args.steps)):
            if value is not None and value < 1:
                raise ConfigError(f"{flag} must be >= 1, got {value}")
        for flag, value in (("--json", args.json), ("--trace", args.trace), ("--mcap", args.mcap)):
            check_output(value, flag)
        policy, env = _policy_and_env(args, task, seed)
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
        # the scalability task: every rover count of its protocol, unless --agents picks one
        settings = task.eval_envs(env) if task is not None and args.agents is None else [("", env)]
        results = [(label, cfg, evaluate(policy, cfg, episodes, seed=seed, trajectories=args.trace is not None))
                   for label, cfg in settings]
    except (ConfigError, CheckpointError, ValueError, FileNotFoundError) as exc:
        print(f"mjswarm-eval: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"mjswarm-eval: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    blocks = {}
    for label, cfg, result in results:
        summary = result.summary()
        resets = sum(r["physics_resets"] > 0 for r in result.records)
        if len(results) == 1:
            _print_table(result, summary)
        print(_summary_line(cfg, episodes, summary, resets))
        if resets:
            print(f"mjswarm-eval: warning: {resets} of {len(result.records)} episodes ended in a physics reset "
                  "(diverged MuJoCo physics; check env.mujoco masses, gains and timestep)", file=sys.stderr)
        blocks[label] = {"summary": summary, "records": result.records}
    label, env, result = results[0]
    if args.json:
        meta = {
            "checkpoint": str(args.path),
            "policy": str(args.path) if str(args.path) in SCRIPTED else "checkpoint",
            "agents": env.num_agents,
            "steps": env.max_steps,
            "layout": env.layout.mode,
            "backend": env.backend,
            "seed": seed,
            "episodes": episodes,
            "task": task.name if task else None,
            "task_changes": _changes(args, task),
        }
        body = blocks[label] if len(blocks) == 1 else {"settings": blocks}
        Path(args.json).write_text(json.dumps({"meta": meta, **body}, indent=1))
    if args.mcap:
        from mjswarm.record.eval_video import record_episodes
        from mjswarm.record.mcap_log import write_episodes_mcap

        write_episodes_mcap(record_episodes(policy, env, episodes, seed=seed), args.mcap)
        print(f"mcap: {args.mcap}")
    if args.trace:
        from mjswarm.record.plots import plot_episode

        plot_episode(result.trajectories[0], args.trace)
        print(f"trace: {args.trace}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
