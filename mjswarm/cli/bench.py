"""mjswarm-bench: the score table of every named task x policy, by each task's evaluation protocol.

mjswarm-bench [--tasks NAME ...] [--policies random heuristic planner baselines benchmarl CKPT NAME=CKPT,CKPT ...]
              --out DIR [--episodes K] [--reps R] [--manifest FILE]

Writes DIR/scores.json (marl-eval's layout under "mjswarm", plus "summary" and "metadata") and DIR/scores.md.
Every finished (task, policy) part is kept in DIR/parts/: run the same command again after a kill and it
continues where it stopped; a part computed under another protocol (--episodes) or checkpoint is recomputed.
Policies: random, heuristic (policy seeds 0, 1, 2: three runs), planner (one run), zero, a run directory or
.pt file (one run), NAME=PATH,PATH,... (one algorithm with a run per checkpoint), baselines (every family of
results/baselines/manifest.json), benchmarl or benchmarl=DIR (each BenchMARL algorithm that
scripts/benchmarl_compare.py trained into results/benchmarl or DIR, its seeds as runs, on the tasks whose
observations it reads). Normalised scores need the random and reference (planner) parts of a task in DIR, from
this bench or an earlier one.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from mjswarm.cli.common import run_cli
from mjswarm.typedconfig import ConfigError

DEFAULT_POLICIES = ["random", "heuristic", "planner", "baselines"]
"""What --policies means when not given: the scripted references and the committed learned policies."""


def build_parser() -> argparse.ArgumentParser:
    from mjswarm.tasks import task_names

    p = argparse.ArgumentParser(prog="mjswarm-bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="+", metavar="NAME",
                   help=f"tasks (default: every available one: {', '.join(task_names(available_only=True))})")
    p.add_argument("--policies", nargs="+", metavar="POLICY", default=DEFAULT_POLICIES,
                   help=f"policies (default: {' '.join(DEFAULT_POLICIES)})")
    p.add_argument("--out", required=True, help="output folder (scores.json, scores.md, parts/)")
    p.add_argument("--episodes", type=int, help="episodes per run instead of each task's protocol (a quick run)")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap replications per interval (default 2000)")
    p.add_argument("--manifest", help="the manifest 'baselines' reads (default: results/baselines/manifest.json)")
    p.add_argument("--threads", type=int, default=1, help="torch threads for learned policies (default 1)")
    return p


def _main(argv: list[str] | None) -> int:
    args = build_parser().parse_args(argv)
    from mjswarm.bench import run_bench
    from mjswarm.bench.policies import DEFAULT_MANIFEST, parse_policies
    from mjswarm.bench.scores import Settings
    from mjswarm.cli.common import check_output
    from mjswarm.tasks import MAX_EVAL_EPISODES, get_task, task_names

    if args.episodes is not None and not 1 <= args.episodes <= MAX_EVAL_EPISODES:
        raise ConfigError(f"--episodes must lie in [1, {MAX_EVAL_EPISODES}], got {args.episodes}")
    if args.reps < 1 or args.threads < 1:
        raise ConfigError(f"--reps and --threads must be >= 1, got {args.reps} and {args.threads}")
    tasks = [get_task(n) for n in (args.tasks or task_names(available_only=True))]
    for task in tasks:
        task.validate()
        task.env_config()  # every task's config builds before anything runs
    if len({t.name for t in tasks}) != len(tasks):
        raise ConfigError("--tasks names a task twice")
    specs = parse_policies(args.policies, Path(args.manifest) if args.manifest else DEFAULT_MANIFEST)
    out = Path(args.out)
    check_output(out / "scores.json", "--out")
    if any(s.kind == "learned" for s in specs):
        import torch

        torch.set_num_threads(args.threads)
    argv_text = " ".join(shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))
    run_bench(tasks, specs, out, args.episodes, Settings(reps=args.reps), command=f"mjswarm-bench {argv_text}")
    print(f"scores: {out / 'scores.md'}, {out / 'scores.json'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """The console script; errors in the input are one line and exit status 2."""
    return run_cli(lambda: _main(argv))()


if __name__ == "__main__":
    sys.exit(main())
