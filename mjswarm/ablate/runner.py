"""The driver: schedule cells as their dependencies finish, record each, skip finished ones.

Cells wait in a ready queue and go to the executor as workers free up: trainings in grid order,
and a training's evaluations, as soon as it finishes, ahead of the trainings still waiting (so a
grid stopped early has evaluated every policy it trained). A failed training blocks its
evaluations (status ``blocked``, naming the failure). Every record
is written by the driver as soon as it arrives, so an interrupted grid resumes where it stopped.

A cell whose process or Ray task dies before reporting (the OOM killer, a lost node) runs again, up to
``retries`` times; a training picks up from its last checkpoint. SIGTERM, SIGINT or SIGUSR1 stop the grid:
nothing new starts, the cells in flight are told to stop (trainings write their checkpoint), every cell
that finished is recorded, and ``GridPreempted`` is raised; ``--resume`` goes on from there.
"""

from __future__ import annotations

import os
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mjswarm.ablate.cells import Cell
from mjswarm.ablate.executors import Executor, LocalExecutor, RayExecutor
from mjswarm.ablate.store import CellStore
from mjswarm.learn.preemption import stop_on_signals


class GridPreempted(Exception):
    """A signal stopped the grid; every cell that finished is recorded."""

    def __init__(self, signum: int, finished: int, left: int) -> None:
        import signal

        self.signum = signum
        super().__init__(f"{signal.Signals(signum).name}: grid stopped with {finished} cells finished and recorded, "
                         f"{left} left; go on with --resume")


@dataclass
class RunOptions:
    """How ``run_cells`` runs a grid."""

    out_dir: str
    """Output directory (cells/, runs/, the report)."""
    workers: int | None = None
    """Concurrent cells; None: os.cpu_count()."""
    ray: str | None = None
    """Ray address ('auto', 'ray://host:10001', or 'local' for a private instance); None: local pool."""
    resume: bool = False
    """Skip cells whose record is ok and whose digest matches; rerun the rest."""
    torch_threads: int | None = None
    """Threads per cell; None: cores // workers (at least 1)."""
    retries: int = 2
    """Times a cell whose worker died before reporting is run again (a training resumes from its checkpoint)."""
    reuse: tuple[str, ...] = ()
    """Other grids' output directories: a cell whose digest matches a finished cell there is not run again;
    its record is copied here (``reused_from`` names the source); see ``reused_cells``."""


def default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def run_cells(
    cells: list[Cell], opts: RunOptions, log: Callable[[str], None] | None = None
) -> dict[str, dict[str, Any]]:
    """Run every cell not already finished; returns all records by cell id."""
    log = log or (lambda text: print(text, file=sys.stderr, flush=True))
    store = CellStore(opts.out_dir)
    if store.any() and not opts.resume:
        raise ValueError(f"{opts.out_dir} already holds cell records; pass --resume or choose another --out")
    workers = opts.workers or default_workers()
    threads = opts.torch_threads or max(1, default_workers() // workers)
    by_id = {c.id: c for c in cells}
    records: dict[str, dict[str, Any]] = {}
    if opts.resume:
        for cell in cells:
            rec = store.read(cell.id)
            if rec is not None and rec.get("status") == "ok" and rec.get("digest") == cell.digest:
                records[cell.id] = rec
    # OUT itself first: a cell renamed since its record was written (an axis added at its reference value) keeps it
    sources = ((opts.out_dir,) if opts.resume and store.any() else ()) + tuple(opts.reuse)
    reused = {r["id"]: r for r in reused_cells([c for c in cells if c.id not in records], opts.out_dir, sources)}
    for cid in drop_missing_checkpoints(cells, {**records, **reused}, opts.out_dir):
        log(f"{cid}: its checkpoint is gone and a cell still to run needs it: training it again")
        records.pop(cid, None)
        reused.pop(cid, None)
    for rec in reused.values():
        store.write(rec)
        records[rec["id"]] = rec
    todo = [c for c in cells if c.id not in records]
    log(f"{len(cells)} cells: {len(records)} finished before or reused, {len(todo)} to run on "
        f"{'ray ' + opts.ray if opts.ray else 'a local pool'} ({workers} workers x {threads} threads)")
    if not todo:
        return records
    executor: Executor = (RayExecutor(opts.out_dir, opts.ray, workers, threads) if opts.ray
                          else LocalExecutor(opts.out_dir, workers, threads))
    waiting: dict[str, list[Cell]] = {}
    # cells ready to run, fed to the executor one free worker at a time: a training's evaluations go to the
    # front as it finishes (they are short), so a grid stopped early has evaluated every policy it trained
    ready: deque[tuple[Cell, str | None]] = deque()
    count, t0 = 0, time.perf_counter()
    attempts: dict[str, int] = {}
    given: dict[str, str | None] = {}
    stopping: int | None = None

    def finish(rec: dict[str, Any]) -> None:
        nonlocal count
        if stopping is not None and rec["status"] != "ok" and (rec.get("lost") or rec["status"] == "preempted"):
            return  # stopped by the signal, not failed: it runs on --resume
        if rec.get("lost") and attempts.get(rec["id"], 0) < opts.retries:
            attempts[rec["id"]] = attempts.get(rec["id"], 0) + 1
            log(f"warning: {rec['id']}: {rec['error']}; running it again (retry {attempts[rec['id']]} of "
                f"{opts.retries}{', from its last checkpoint' if rec['kind'] == 'train' else ''})")
            executor.submit(by_id[rec["id"]], given[rec["id"]])
            return
        store.write(rec)
        records[rec["id"]] = rec
        count += 1
        extra = f": {rec.get('error', '')}" if rec["status"] != "ok" else ""
        log(f"[{count}/{len(todo)}] {rec['status']:7s} {rec['id']} ({rec.get('wall_s', 0.0):.1f} s){extra}")
        for child in waiting.pop(rec["id"], []):
            launch(child)

    def launch(cell: Cell) -> None:
        if cell.depends is None:
            ready.append((cell, None))
            return
        parent = records.get(cell.depends)
        if parent is None:
            waiting.setdefault(cell.depends, []).append(cell)
        elif parent["status"] != "ok":
            finish(_blocked(cell, parent))
        elif cell.kind == "eval":
            ready.appendleft((cell, parent["result"]["checkpoint"]))
        else:  # a fine-tuning: after the trainings already waiting
            ready.append((cell, parent["result"]["checkpoint"]))

    def feed() -> None:
        while ready and stopping is None and executor.pending() < workers:
            cell, checkpoint = ready.popleft()
            given[cell.id] = checkpoint
            executor.submit(cell, checkpoint)

    try:
        with stop_on_signals() as stop:
            for cell in todo:
                if cell.depends is not None and cell.depends not in by_id:
                    raise ValueError(f"cell {cell.id} depends on unknown cell {cell.depends}")
                launch(cell)
            feed()
            while executor.pending():
                if stop and stopping is None:
                    stopping = stop.signum
                    log(f"stopping: {executor.pending()} cell(s) in flight are told to stop (trainings write their "
                        "checkpoint); nothing new starts")
                    executor.interrupt(stopping)
                rec = executor.next_done(timeout=0.5)
                if rec is not None:
                    finish(rec)
                    feed()
    finally:
        executor.close()
    left = [c.id for c in todo if c.id not in records]
    if stopping is not None:
        raise GridPreempted(stopping, count, len(left))
    if left:
        raise RuntimeError(f"cells never ran (their dependencies never reported): {left}")
    log(f"grid done in {time.perf_counter() - t0:.1f} s")
    return records


def reused_cells(cells: list[Cell], out_dir: str, sources: tuple[str, ...]) -> list[dict[str, Any]]:
    """Records for the cells among ``cells`` that another grid in ``sources`` already finished with the same
    digest (the same resolved config, budget and, for an evaluation, the same training), rewritten for this
    grid: its cell id and labels, a training's checkpoint path relative to ``out_dir``. A training's checkpoint
    may be gone (grids commit records, not checkpoints): ``drop_missing_checkpoints`` says which of those must
    train again."""
    found: dict[str, tuple[Path, dict[str, Any]]] = {}
    for source in sources:
        src = Path(source)
        if not (src / "cells").is_dir():
            raise ValueError(f"--reuse {source}: no cells/ directory there (not a grid's output directory)")
        for path in sorted((src / "cells").glob("*.json")):
            rec = CellStore(src).read(path.stem)
            if rec and rec.get("status") == "ok" and rec.get("digest"):
                found.setdefault(rec["digest"], (src, rec))
    out = []
    for cell in cells:
        if cell.digest not in found or found[cell.digest][1].get("kind") != cell.kind:
            continue
        src, rec = found[cell.digest]
        new = {**rec, "id": cell.id, "labels": cell.labels, "depends": cell.depends,
               "reused_from": str(src / "cells" / f"{rec['id']}.json")}
        if cell.kind == "train":
            new["result"] = {**rec["result"],
                             "checkpoint": os.path.relpath(src / rec["result"]["checkpoint"], out_dir)}
        out.append(new)
    return out


def drop_missing_checkpoints(cells: list[Cell], records: dict[str, dict[str, Any]], out_dir: str) -> list[str]:
    """Finished trainings in ``records`` whose checkpoint is not on disk although a cell without a record (an
    evaluation, a fine-tuning) needs it, directly or through another such training: they must train again.
    Where every cell that needs a checkpoint is finished, its training's record stands without it."""
    needs: dict[str, list[str]] = {}
    for cell in cells:
        if cell.depends is not None:
            needs.setdefault(cell.depends, []).append(cell.id)
    kept = dict(records)
    dropped: list[str] = []
    changed = True
    while changed:
        changed = False
        for cid, rec in list(kept.items()):
            if rec.get("kind") != "train" or (Path(out_dir) / rec["result"]["checkpoint"]).is_file():
                continue
            if any(child not in kept for child in needs.get(cid, [])):
                del kept[cid]
                dropped.append(cid)
                changed = True
    return dropped


def _blocked(cell: Cell, parent: dict[str, Any]) -> dict[str, Any]:
    return {
        "id": cell.id, "kind": cell.kind, "labels": cell.labels, "digest": cell.digest, "depends": cell.depends,
        "status": "blocked", "error": f"training cell {parent['id']} {parent['status']}: {parent.get('error', '')}",
        "started": time.time(), "wall_s": 0.0,
    }
