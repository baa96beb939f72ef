"""``mjswarm-render``: render episodes of a policy to an H.264 mp4 (MuJoCo off-screen, EGL) and an MCAP log.

    mjswarm-render RUN_DIR|CHECKPOINT --out FILE.mp4 [--backend mujoco|kinematic] [--camera top|follow|orbit]
                   [--size PIXELS] [--episodes K] [--seed S] [--mcap FILE.mcap] [--strip FILE.png]
    mjswarm-render --policy random|zero|heuristic|planner [--config FILE] [--set key=value ...] --out FILE.mp4 ...
    mjswarm-render RUN_DIR|CHECKPOINT|--policy NAME --task NAME --out FILE.mp4 ...

--task NAME (mjswarm-tasks lists them) plays the policy in the task's environment, a checkpoint included (its
LIDAR must match the task's), from the task's evaluation seed unless --seed gives another: the episodes the
score table plays, e.g. a kinematic policy on thesis_rich_mujoco_terrain.

Both backends are replayed in the mujoco backend's scene of the episode's layout (``build_scene``),
so they look alike.
Set MUJOCO_GL=osmesa to render through OSMesa instead of EGL.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from mjswarm.cli.common import add_config_args, check_seed
from mjswarm.envs import BACKENDS
from mjswarm.policies import SCRIPTED
from mjswarm.tasks import BASE_PRESET, check_policy_fits, get_task
from mjswarm.typedconfig import ConfigError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mjswarm-render", description=__doc__.split("\n\n")[0],
                                epilog="\n\n".join(__doc__.split("\n\n")[1:]),
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", nargs="?", help="run directory or checkpoint file (or use --policy)")
    p.add_argument("--policy", choices=SCRIPTED, help="a scripted policy instead of a checkpoint")
    add_config_args(p)
    p.add_argument("--task", help="a named task (mjswarm-tasks): its environment and evaluation seed")
    p.add_argument("--out", required=True, type=Path, help="the mp4 to write")
    p.add_argument("--backend", choices=BACKENDS, help="override env.backend")
    p.add_argument("--camera", choices=["top", "follow", "orbit"], default="top")
    p.add_argument("--size", type=int, default=480, help="frame width and height in pixels (even)")
    p.add_argument("--episodes", type=int, default=1)
    p.add_argument("--seed", type=int,
                   help="seed of the first episode (then seed + 1, ...; default: the task's evaluation seed, else 0)")
    p.add_argument("--steps", type=int, help="stop each episode after this many steps (default: env.max_steps)")
    p.add_argument("--mcap", type=Path, help="also log the episodes to this MCAP file (Foxglove)")
    p.add_argument("--strip", type=Path, help="also draw the first episode as a strip of 5 time-step panels")
    p.add_argument("--beams-of", type=int, default=0, help="rover whose LIDAR beams are drawn; -1 for none")
    p.add_argument("--trail", type=int, default=20, help="moves each rover's fading trail shows")
    p.add_argument("--fps", type=float, default=10.0)
    return p


def first_seed(args: argparse.Namespace) -> int:
    """--seed, else the task's evaluation seed, else 0 (checked)."""
    seed = args.seed if args.seed is not None else get_task(args.task).protocol.seed if args.task else 0
    check_seed(seed)
    return seed


def _load(args: argparse.Namespace, seed: int):
    """(policy, config or env config) from the positional checkpoint (in its own environment or --task's) or
    --policy (in --config/--set's or --task's with --set over it)."""
    from mjswarm.config import load_config
    from mjswarm.learn.named_policy import load_named_policy

    if (args.checkpoint is None) == (args.policy is None):
        raise ValueError(f"give either a checkpoint / run directory or --policy {'|'.join(SCRIPTED)}")
    task = get_task(args.task) if args.task else None
    if task is not None and args.config:
        raise ConfigError("--task brings its environment: drop --config (--set overrides the task's settings)")
    if args.checkpoint is not None:
        if args.config or args.overrides:
            raise ValueError("--config/--set apply to --policy only: a checkpoint brings its own config")
        policy, cfg = load_named_policy(args.checkpoint, seed=seed)
        if task is None:
            return policy, cfg
        env = task.env_config()
        check_policy_fits(policy, env)
        return policy, env
    cfg = task.config(BASE_PRESET, args.overrides) if task else load_config(args.config, args.overrides)
    policy, _ = load_named_policy(args.policy, cfg.env, seed)
    return policy, cfg


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        from mjswarm.gl import select_gl_backend

        backend = select_gl_backend()  # first: mujoco binds its GL backend when imported
        if args.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
        if not (math.isfinite(args.fps) and 0 < args.fps <= 240):
            raise ValueError(f"--fps must lie in (0, 240], got {args.fps}")
        if args.steps is not None and args.steps < 1:
            raise ValueError(f"--steps must be >= 1, got {args.steps}")
        if args.trail < 0:
            raise ValueError(f"--trail must be >= 0 (0: no trail), got {args.trail}")
        seed = first_seed(args)
        policy, cfg = _load(args, seed)
        from mjswarm.record.eval_video import record_eval_video

        t0 = time.perf_counter()
        records = record_eval_video(
            policy, cfg, args.out, seed=seed, episodes=args.episodes, size=args.size, camera=args.camera,
            backend=args.backend, mcap=args.mcap, trail=args.trail,
            beams_of=None if args.beams_of < 0 else args.beams_of, fps=args.fps, max_steps=args.steps,
        )
        if args.strip is not None:
            from mjswarm.record.plots import plot_time_strip

            plot_time_strip(records[0], args.strip)
    except (ConfigError, ValueError, FileNotFoundError, RuntimeError) as exc:
        # RuntimeError covers GLUnavailableError, VideoError and the learner's CheckpointError
        print(f"mjswarm-render: error: {exc}", file=sys.stderr)
        return 2
    frames = sum(r.steps + 1 for r in records)
    # the scenario's own headline where the episode ended (coverage: area, not targets); targets if cut short
    results = "; ".join(r.headline or f"{r.found_by(r.steps)}/{r.total_targets} targets by step {r.steps}"
                        for r in records)
    print(f"{len(records)} episode(s), {frames} frames in {time.perf_counter() - t0:.1f} s ({backend}): "
          f"{results}; wrote {', '.join(str(p) for p in (args.out, args.mcap, args.strip) if p)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
