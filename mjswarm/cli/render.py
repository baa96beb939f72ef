"""``mjswarm-render``: render episodes of a policy to an H.264 mp4 (MuJoCo off-screen, EGL) and an MCAP log.

    mjswarm-render RUN_DIR|CHECKPOINT --out FILE.mp4 [--backend mujoco|kinematic] [--camera top|follow|orbit]
                   [--size PIXELS] [--episodes K] [--seed S] [--mcap FILE.mcap] [--strip FILE.png]
    mjswarm-render --policy random|zero|heuristic|planner [--config FILE] [--set key=value ...] --out FILE.mp4 ...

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
from mjswarm.typedconfig import ConfigError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mjswarm-render", description=__doc__.split("\n\n")[0],
                                epilog="\n\n".join(__doc__.split("\n\n")[1:]),
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", nargs="?", help="run directory or checkpoint file (or use --policy)")
    p.add_argument("--policy", choices=SCRIPTED, help="a scripted policy instead of a checkpoint")
    add_config_args(p)
    p.add_argument("--out", required=True, type=Path, help="the mp4 to write")
    p.add_argument("--backend", choices=BACKENDS, help="override env.backend")
    p.add_argument("--camera", choices=["top", "follow", "orbit"], default="top")
    p.add_argument("--size", type=int, default=480, help="frame width and height in pixels (even)")
    p.add_argument("--episodes", type=int, default=1)
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed + 1, ...)")
    p.add_argument("--steps", type=int, help="stop each episode after this many steps (default: env.max_steps)")
    p.add_argument("--mcap", type=Path, help="also log the episodes to this MCAP file (Foxglove)")
    p.add_argument("--strip", type=Path, help="also draw the first episode as a strip of 5 time-step panels")
    p.add_argument("--beams-of", type=int, default=0, help="rover whose LIDAR beams are drawn; -1 for none")
    p.add_argument("--trail", type=int, default=20, help="moves each rover's fading trail shows")
    p.add_argument("--fps", type=float, default=10.0)
    return p


def _load(args: argparse.Namespace):
    """(policy, env config) from the positional checkpoint or --policy with --config/--set."""
    from mjswarm.config import load_config
    from mjswarm.learn.named_policy import load_named_policy

    if (args.checkpoint is None) == (args.policy is None):
        raise ValueError(f"give either a checkpoint / run directory or --policy {'|'.join(SCRIPTED)}")
    if args.checkpoint is not None:
        if args.config or args.overrides:
            raise ValueError("--config/--set apply to --policy only: a checkpoint brings its own config")
        policy, cfg = load_named_policy(args.checkpoint, seed=args.seed)
        return policy, cfg
    cfg = load_config(args.config, args.overrides)
    policy, _ = load_named_policy(args.policy, cfg.env, args.seed)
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
        check_seed(args.seed)
        policy, cfg = _load(args)
        from mjswarm.record.eval_video import record_eval_video

        t0 = time.perf_counter()
        records = record_eval_video(
            policy, cfg, args.out, seed=args.seed, episodes=args.episodes, size=args.size, camera=args.camera,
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
    found = ", ".join(f"{r.found_by(r.steps)}/{r.total_targets}" for r in records)
    print(f"{len(records)} episode(s), {frames} frames in {time.perf_counter() - t0:.1f} s ({backend}); "
          f"targets found {found}; wrote {', '.join(str(p) for p in (args.out, args.mcap, args.strip) if p)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
