"""Argument pieces shared by the console scripts."""

from __future__ import annotations

import argparse
import os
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
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{flag} {str(path)!r} is a directory; give a file name")
    folder = path.parent if str(path.parent) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{flag} {str(path)!r}: cannot create its folder: {exc.strerror or exc}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ConfigError(f"{flag} {str(path)!r}: folder {str(folder)!r} is not writable")
    return path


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
