"""``mjswarm-ablate``: run a grid of trainings and evaluations, then write its report.

    mjswarm-ablate GRID.yaml [--workers K] [--ray ADDRESS] [--resume] [--reuse DIR] [--out DIR] [--report-only]

Cells run in a local process pool (spawn, ``--workers`` at a time, default: the machine's
cores) or, with ``--ray ADDRESS``, as Ray tasks on an existing cluster (``--ray local`` starts
a private instance). Each finished cell is stored in ``OUT/cells/<id>.json``; ``--resume``
skips those; ``--reuse DIR`` takes the cells another grid already finished with the same
digest: its evaluations as recorded, its trainings where their checkpoints are on disk (or where
nothing left to run here needs them). On a multi-node Ray cluster ``OUT`` must be
a path every node sees (a shared filesystem): trainings write checkpoints there and evaluations
read them. ``OUT`` defaults to ``results/<grid name>``. A cell whose process or Ray task dies is run
again (``--retries``, a training from its last checkpoint). SIGTERM, SIGINT or SIGUSR1 stop the grid:
the cells in flight are told to stop (trainings write their checkpoint), finished ones are recorded.
Exit status: 0 when every cell is ok, 1 when some failed (the report lists them), 2 for an invalid
grid, 128 + N when signal N stopped it (143 SIGTERM): ``--resume`` goes on.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from mjswarm.ablate.cells import expand
from mjswarm.ablate.grid import load_grid
from mjswarm.ablate.report import write_report
from mjswarm.ablate.runner import GridPreempted, RunOptions, run_cells
from mjswarm.ablate.store import CellStore
from mjswarm.cli.common import run_cli


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mjswarm-ablate", description=__doc__.split("\n\n")[0])
    p.add_argument("grid", type=Path, help="grid YAML (see mjswarm/ablate/grid.py)")
    p.add_argument("--workers", type=int, help="cells at a time (default: os.cpu_count())")
    p.add_argument("--ray", metavar="ADDRESS", help="run cells as Ray tasks on this cluster ('local': start one)")
    p.add_argument("--resume", action="store_true", help="skip cells already finished in OUT")
    p.add_argument("--out", type=Path, help="output directory (default: results/<grid name>)")
    p.add_argument("--threads", type=int, help="torch threads per cell (default: cores // workers)")
    p.add_argument("--reuse", type=Path, action="append", default=[], metavar="DIR",
                   help="another grid's output directory whose finished cells with the same digest are "
                        "reused instead of run again (repeatable)")
    p.add_argument("--retries", type=int, default=2,
                   help="times a cell whose process or Ray task died is run again (default: 2)")
    p.add_argument("--report-only", action="store_true", help="only rewrite the report from OUT/cells")
    p.add_argument("--dry-run", action="store_true", help="validate the grid and list its cells")
    return p


def _main() -> int:
    args = build_parser().parse_args()
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if args.threads is not None and args.threads < 1:
        raise ValueError(f"--threads must be >= 1, got {args.threads}")
    if args.retries < 0:
        raise ValueError(f"--retries must be >= 0, got {args.retries}")
    grid = load_grid(args.grid)
    cells = expand(grid)
    out = args.out or Path("results") / grid.name
    if args.dry_run:
        for cell in cells:
            print(f"{cell.kind:5s} {cell.id}")
        print(f"{len(cells)} cells ({sum(c.kind == 'train' for c in cells)} trainings)")
        return 0
    command = "mjswarm-ablate " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    if args.report_only:
        store = CellStore(out)
        records = {c.id: r for c in cells if (r := store.read(c.id)) is not None}
        command = f"{_run_command(out)}\n# report rewritten from OUT/cells with: {command}"
    else:
        out.mkdir(parents=True, exist_ok=True)
        (out / "command.txt").write_text(command + "\n")
        threads = args.threads or grid.budgets.torch_threads  # the command line wins over the grid file
        opts = RunOptions(str(out), args.workers, args.ray, args.resume, threads, args.retries,
                          tuple(map(str, args.reuse)))
        try:
            records = run_cells(cells, opts)
        except GridPreempted as exc:
            print(f"mjswarm-ablate: {exc}", file=sys.stderr)
            return 128 + exc.signum
    path = write_report(grid, str(args.grid), cells, records, out, command)
    bad = [c.id for c in cells if records.get(c.id, {}).get("status") != "ok"]
    print(f"report: {path} ({len(cells) - len(bad)}/{len(cells)} cells ok)")
    if bad:
        print(f"{len(bad)} cells not ok, e.g. {bad[0]}: see {path}", file=sys.stderr)
        return 1
    return 0


def _run_command(out: Path) -> str:
    """The command that ran the cells: OUT/command.txt, else the first code block of an older report."""
    if (out / "command.txt").is_file():
        return (out / "command.txt").read_text().strip()
    report = out / "report.md"
    if report.is_file() and "```\n" in report.read_text():
        return report.read_text().split("```\n", 1)[1].split("\n```", 1)[0].split("\n#")[0].strip()
    return "(unknown: no OUT/command.txt)"


def _main_ray_errors() -> int:
    try:
        return _main()
    except RuntimeError as exc:  # --ray that cannot connect, or Ray not installed
        if "--ray" not in str(exc):
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 2


main = run_cli(_main_ray_errors)

if __name__ == "__main__":
    sys.exit(main())
