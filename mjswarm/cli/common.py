"""Argument pieces shared by the console scripts."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from mjswarm.typedconfig import ConfigError


def add_set_arg(parser: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE ...``, the same for every tool: one or more values after each --set, repeatable."""
    parser.add_argument("--set", dest="overrides", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                        help="override config fields by their dotted paths, e.g. --set env.num_agents=3 "
                             "algo.name=ippo (repeatable)")


def add_config_args(parser: argparse.ArgumentParser, required: bool = False) -> None:
    parser.add_argument("--config", required=required,
                        help="YAML config file or a packaged preset (quick, mujoco/slide, ...); defaults when omitted")
    add_set_arg(parser)


def check_output(path: str | Path | None, flag: str) -> Path | None:
    """Fail before any work if ``path`` (the value of ``flag``) cannot be written: its folder is created."""
    if path is None:
        return None
    from mjswarm.record.video import VideoError, check_writable

    try:
        return check_writable(path)
    except VideoError as exc:  # the one path check, named after the flag that gave the path
        raise ConfigError(f"{flag}: {exc}") from None


def check_seed(seed: int | None, flag: str = "--seed") -> None:
    if seed is not None and seed < 0:
        raise ConfigError(f"{flag} must be >= 0, got {seed}")


def run_cli(main: Callable[[], int]) -> Callable[[], int]:
    """Turn configuration and input errors into one clear line and exit status 2."""

    def wrapped() -> int:
        from mjswarm.learn.checkpoint import CheckpointError

        try:
            return main() or 0
        except (ConfigError, ValueError, CheckpointError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""
            print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
            return 2

    return wrapped
