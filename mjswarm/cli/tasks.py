"""mjswarm-tasks: the named tasks, one line each (``--json``: every field, for tools).

mjswarm-tasks [--json]

A task is a scenario, the environment settings that define it and its evaluation protocol (held-out seed,
episodes, step budget, primary metric); ``mjswarm-train --task NAME``, ``mjswarm-eval CKPT --task NAME`` and
``mjswarm-bench --tasks NAME ...`` use them (mjswarm/tasks.py).
"""

from __future__ import annotations

import argparse
import json
import sys

from mjswarm.cli.common import run_cli


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mjswarm-tasks", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true", help="print every task as JSON (a list of objects)")
    return p


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    from mjswarm.tasks import TASKS

    if args.json:
        print(json.dumps([t.to_dict() for t in TASKS.values()], indent=1))
    else:
        for task in TASKS.values():
            print(task.line())
    return 0


def main(argv: list[str] | None = None) -> int:
    """The console script."""
    return run_cli(lambda: _main(argv))()


if __name__ == "__main__":
    sys.exit(main())
