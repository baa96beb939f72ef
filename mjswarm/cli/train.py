"""mjswarm-train: train MAPPO / IPPO from a YAML config.

mjswarm-train --config configs/quick.yaml [--set a.b=c ...] [--out DIR] [--device cpu|cuda|auto]
mjswarm-train --config quick ...        (a preset shipped in the package, from any directory)
mjswarm-train --resume RUN_DIR [--set train.total_samples=...]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from mjswarm.cli.common import add_set_arg
from mjswarm.config import ConfigError, config_from_dict, load_config
from mjswarm.learn.checkpoint import CheckpointError, checkpoint_config, load_checkpoint
from mjswarm.learn.trainer import RunDirError, TrainingDiverged, train
from mjswarm.typedconfig import merge, parse_overrides, read_mapping


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="mjswarm-train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--config", help="YAML config (base: files are merged underneath), or a packaged preset: "
                                     "quick, default, ippo, mujoco/slide, mujoco/diffdrive, thesis/...")
    add_set_arg(p)
    p.add_argument("--out", help="run directory (default: train.out_dir/<config name>-<time>)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue a run from RUN_DIR/checkpoints/last.pt")
    p.add_argument("--device", choices=["cpu", "cuda", "auto"], help="overrides train.device")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    overrides = list(args.overrides)
    if args.device:
        overrides.append(f"train.device={args.device}")
    run_dir: Path | None = None
    try:
        if args.resume:
            if args.config:
                raise ConfigError(
                    "--resume takes the config stored in the run; drop --config (use --set to change train.*)"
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
            if not args.config:
                raise ConfigError("--config FILE is required (or --resume RUN_DIR)")
            cfg = load_config(args.config, overrides)
            if args.out:
                run_dir = Path(args.out)
            else:
                name = cfg.train.run_name or f"{Path(args.config).stem}-{time.strftime('%Y%m%d-%H%M%S')}"
                run_dir = Path(cfg.train.out_dir) / name
        print(f"run directory: {run_dir}", file=sys.stderr)
        result = train(cfg, run_dir, resume=bool(args.resume))
    except (ConfigError, CheckpointError, RunDirError) as exc:
        print(f"mjswarm-train: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an unusable run directory: under a file, read-only, disk full
        where = exc.filename if exc.filename is not None else run_dir
        print(f"mjswarm-train: error: cannot write {str(where)!r}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except TrainingDiverged as exc:
        print(f"mjswarm-train: training stopped: {exc}", file=sys.stderr)
        return 3
    print(f"done: {result['iteration']} iterations, {result['samples']} agent-samples -> {run_dir}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
