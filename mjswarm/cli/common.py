"""Argument pieces shared by the console scripts."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from mjswarm.typedconfig import ConfigError


def add_config_args(parser: argparse.ArgumentParser, required: bool = False) -> None:
    parser.add_argument("--config", required=required, help="YAML config file (defaults when omitted)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config field by its dotted path, e.g. env.num_agents=3 (repeatable)")


def run_cli(main: Callable[[], int]) -> Callable[[], int]:
    """Turn configuration and input errors into one clear line and exit status 2."""

    def wrapped() -> int:
        try:
            return main() or 0
        except (ConfigError, ValueError, FileNotFoundError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2

    return wrapped
