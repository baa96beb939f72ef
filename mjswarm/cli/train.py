"""mjswarm-train: train MAPPO / IPPO from a YAML config.

mjswarm-train --config configs/quick.yaml [--set a.b=c ...] [--out DIR] [--device cpu|cuda|auto]
mjswarm-train --config quick ...        (a preset shipped in the package, from any directory)
mjswarm-train --resume RUN_DIR [--set train.total_samples=...]
mjswarm-train ... --set env.workers=4 [--ray ADDRESS]    (rollouts in 4 worker processes, or 4 Ray actors)
mjswarm-train --task NAME [--config FILE|PRESET] [--set ...]   (a named task: mjswarm-tasks lists them)

--task NAME puts the task's environment settings over the config (default: the task's preset) and refuses a
--set that changes them or a train.seed whose training resets could reach the task's held-out evaluation seeds.

SIGTERM, SIGINT and SIGUSR1 stop the run at the end of the iteration in flight with its checkpoint written
(a second one stops it at once); a rollout worker that dies is restarted (train.max_worker_restarts).

Exit status: 0 done; 2 bad config, checkpoint or run directory; 3 training stopped (a non-finite loss,
unstable physics, rollout workers that keep dying; the last checkpoint is kept); 128 + N stopped by signal N
(143 SIGTERM, 130 SIGINT, 138 SIGUSR1) with last.pt holding the iteration it finished: --resume continues
bit-identically.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from mjswarm.cli.common import add_set_arg
from mjswarm.config import ConfigError, config_from_dict, load_config
from mjswarm.learn.checkpoint import CheckpointError, checkpoint_config, load_checkpoint
from mjswarm.learn.preemption import Preempted, exit_status
from mjswarm.learn.recovery import WorkersKeepDying
from mjswarm.learn.trainer import RunDirError, TrainingDiverged, train
from mjswarm.tasks import get_task
from mjswarm.typedconfig import merge, parse_overrides, read_mapping


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mjswarm-train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--config", help="YAML config (base: files are merged underneath), or a packaged preset: "
                                     "quick, default, ippo, mujoco/slide, mujoco/diffdrive, thesis/...")
    add_set_arg(p)
    p.add_argument("--task", help="a named task (mjswarm-tasks): its environment over --config (default: the task's "
                                   "preset)")
    p.add_argument("--out", help="run directory (default: train.out_dir/<task or config name>-<time>)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue a run from RUN_DIR/checkpoints/last.pt")
    p.add_argument("--device", choices=["cpu", "cuda", "auto"], help="overrides train.device")
    p.add_argument("--ray", metavar="ADDRESS", help="step the env.workers shards as Ray actors on this cluster "
                                                    "('auto', 'ray://host:10001', 'local'); sets env.ray")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    overrides = list(args.overrides)
    if args.device:
        overrides.append(f"train.device={args.device}")
    if args.ray:
        overrides.append(f"env.ray={args.ray}")
    run_dir: Path | None = None
    try:
        if args.resume:
            if args.config or args.task:
                raise ConfigError(
                    "--resume takes the config stored in the run; drop --config/--task (use --set to change train.*)"
                )
            run_dir = Path(args.resume)
            last = run_dir / "checkpoints" / "last.pt"
            if last.is_file():
                base = checkpoint_config(load_checkpoint(last))
            elif (run_dir / "config.yaml").is_file():  # killed before its first checkpoint: start it over
                base = read_mapping(run_dir / "config.yaml", "run config")
            else:
                raise CheckpointError(f"{str(run_dir)!r} is not a run directory (neither {last} nor config.yaml)")
            cfg = config_from_dict(merge(base, parse_overrides(overrides)))
        else:
            if args.task:
                task = get_task(args.task)
                cfg = task.config(args.config, overrides)
                task.check_train_seed(cfg.train.seed)
            elif not args.config:
                raise ConfigError("--config FILE or --task NAME is required (or --resume RUN_DIR)")
            else:
                cfg = load_config(args.config, overrides)
            if args.out:
                run_dir = Path(args.out)
            else:
                stem = args.task or Path(args.config).stem
                name = cfg.train.run_name or f"{stem}-{time.strftime('%Y%m%d-%H%M%S')}"
                run_dir = Path(cfg.train.out_dir) / name
        print(f"run directory: {run_dir}", file=sys.stderr)
        result = train(cfg, run_dir, resume=bool(args.resume))
    except Preempted as exc:
        print(f"mjswarm-train: {exc}", file=sys.stderr)
        return exit_status(exc.signum)
    except (ConfigError, CheckpointError, RunDirError) as exc:
        print(f"mjswarm-train: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an unusable run directory: under a file, read-only, disk full
        where = exc.filename if exc.filename is not None else run_dir
        print(f"mjswarm-train: error: cannot write {str(where)!r}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except (TrainingDiverged, WorkersKeepDying) as exc:
        print(f"mjswarm-train: training stopped: {exc}", file=sys.stderr)
        return 3
    print(f"done: {result['iteration']} iterations, {result['samples']} agent-samples -> {run_dir}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
