"""Where cells run: a local process pool (spawn) or Ray tasks on an existing cluster.

Both take ``submit(cell, checkpoint)`` and hand back finished records one at a time with
``next_done()``, in the order they finish. A record whose worker died before reporting has ``lost``
set (the driver may run the cell again). ``interrupt(signum)`` asks the cells in flight to stop: local
trainings get a signal and stop at an iteration boundary with their checkpoint written; Ray tasks are
cancelled (a training keeps its last periodic checkpoint).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import time
from typing import Any, Protocol

from mjswarm.ablate.cells import Cell
from mjswarm.ablate.jobs import run_cell
from mjswarm.processes import connect_ray, die_with_parent


class Executor(Protocol):
    def submit(self, cell: Cell, checkpoint: str | None) -> None: ...
    def next_done(self, timeout: float | None = None) -> dict[str, Any] | None: ...
    def pending(self) -> int: ...
    def interrupt(self, signum: int) -> None: ...
    def close(self) -> None: ...


def _pool_worker() -> None:
    """A cell process dies with the driver and ignores the signals a scheduler sends the whole job: the driver
    passes them on (``interrupt``), and a training handles them itself while it runs (stop_on_signals)."""
    die_with_parent()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGUSR1):
        signal.signal(sig, signal.SIG_IGN)


def forwarded(signum: int) -> int:
    """The signal a driver sends its cells on ``signum``: one of another kind, so that a cell that got ``signum``
    itself too (the whole process group, a Slurm job step) counts one request, not two (a second of the same
    kind stops a training at once)."""
    return signal.SIGTERM if signum == signal.SIGUSR1 else signal.SIGUSR1


def _lost(cell: Cell, error: BaseException) -> dict[str, Any]:
    """Record of a cell whose worker died before it could report."""
    import traceback

    return {
        "id": cell.id, "kind": cell.kind, "labels": cell.labels, "digest": cell.digest, "depends": cell.depends,
        "status": "failed", "error": f"worker lost: {type(error).__name__}: {error}",
        "traceback": "".join(traceback.format_exception(error)), "started": time.time(), "wall_s": 0.0,
        "lost": True,
    }


class LocalExecutor:
    """``workers`` spawned processes on this machine (each dies with the driver)."""

    def __init__(self, out_dir: str, workers: int, threads: int) -> None:
        self.out_dir, self.workers, self.threads = out_dir, workers, threads
        self.pool = self._pool()
        self.futures: dict[cf.Future, tuple[Cell, str | None]] = {}

    def _pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=_pool_worker)

    def submit(self, cell: Cell, checkpoint: str | None) -> None:
        fut = self.pool.submit(run_cell, cell.to_dict(), self.out_dir, self.threads, checkpoint)
        self.futures[fut] = (cell, checkpoint)

    def pending(self) -> int:
        return len(self.futures)

    def next_done(self, timeout: float | None = None) -> dict[str, Any] | None:
        done, _ = cf.wait(list(self.futures), timeout=timeout, return_when=cf.FIRST_COMPLETED)
        if not done:
            return None
        fut = next(iter(done))
        cell, _ = self.futures.pop(fut)
        try:
            return fut.result()
        except Exception as exc:  # BrokenProcessPool: a worker died (e.g. killed for memory)
            if isinstance(exc, cf.process.BrokenProcessPool):
                self._renew()
            return _lost(cell, exc)

    def _renew(self) -> None:
        """A dead worker breaks the whole pool: start a new one and resubmit the cells it took down."""
        queued = list(self.futures.items())
        self.pool.shutdown(wait=False, cancel_futures=True)
        self.pool = self._pool()
        self.futures = {}
        for fut, (cell, checkpoint) in queued:
            if fut.done() and not fut.cancelled() and not isinstance(fut.exception(), cf.process.BrokenProcessPool):
                self.futures[fut] = (cell, checkpoint)
            else:
                self.submit(cell, checkpoint)

    def interrupt(self, signum: int) -> None:
        for proc in list(getattr(self.pool, "_processes", {}).values()):
            try:
                os.kill(proc.pid, forwarded(signum))
            except (ProcessLookupError, AttributeError):
                pass
        for fut in self.futures:
            fut.cancel()  # cells not started yet

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class RayExecutor:
    """One Ray task per cell on the cluster at ``address`` ('local': start a private instance)."""

    def __init__(self, out_dir: str, address: str, workers: int, threads: int) -> None:
        ray, self.owned = connect_ray(address, workers * threads)
        self.ray = ray
        self.out_dir = out_dir
        self.task = ray.remote(num_cpus=threads, max_retries=0)(run_cell)
        self.threads = threads
        self.refs: dict[Any, Cell] = {}

    def submit(self, cell: Cell, checkpoint: str | None) -> None:
        ref = self.task.remote(cell.to_dict(), self.out_dir, self.threads, checkpoint)
        self.refs[ref] = cell

    def pending(self) -> int:
        return len(self.refs)

    def next_done(self, timeout: float | None = None) -> dict[str, Any] | None:
        ready, _ = self.ray.wait(list(self.refs), num_returns=1, timeout=timeout)
        if not ready:
            return None
        ref = ready[0]
        cell = self.refs.pop(ref)
        try:
            return self.ray.get(ref)
        except Exception as exc:  # the task's worker died (RayTaskError / WorkerCrashedError)
            return _lost(cell, exc)

    def interrupt(self, signum: int) -> None:
        for ref in self.refs:
            self.ray.cancel(ref)

    def close(self) -> None:
        if self.owned:
            self.ray.shutdown()
