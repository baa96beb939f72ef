"""Where cells run: a local process pool (spawn) or Ray tasks on an existing cluster.

Both take ``submit(cell, checkpoint)`` and hand back finished records one at a time with
``next_done()``, in the order they finish.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import time
from typing import Any, Protocol

from mjswarm.ablate.cells import Cell
from mjswarm.ablate.jobs import run_cell
from mjswarm.processes import connect_ray, die_with_parent


class Executor(Protocol):
    def submit(self, cell: Cell, checkpoint: str | None) -> None: ...
    def next_done(self) -> dict[str, Any]: ...
    def pending(self) -> int: ...
    def close(self) -> None: ...


def _lost(cell: Cell, error: BaseException) -> dict[str, Any]:
    """Record of a cell whose worker died before it could report."""
    import traceback

    return {
        "id": cell.id, "kind": cell.kind, "labels": cell.labels, "digest": cell.digest, "depends": cell.depends,
        "status": "failed", "error": f"worker lost: {type(error).__name__}: {error}",
        "traceback": "".join(traceback.format_exception(error)), "started": time.time(), "wall_s": 0.0,
    }


class LocalExecutor:
    """``workers`` spawned processes on this machine (each dies with the driver)."""

    def __init__(self, out_dir: str, workers: int, threads: int) -> None:
        self.out_dir, self.workers, self.threads = out_dir, workers, threads
        self.pool = self._pool()
        self.futures: dict[cf.Future, tuple[Cell, str | None]] = {}

    def _pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=die_with_parent)

    def submit(self, cell: Cell, checkpoint: str | None) -> None:
        fut = self.pool.submit(run_cell, cell.to_dict(), self.out_dir, self.threads, checkpoint)
        self.futures[fut] = (cell, checkpoint)

    def pending(self) -> int:
        return len(self.futures)

    def next_done(self) -> dict[str, Any]:
        done, _ = cf.wait(list(self.futures), return_when=cf.FIRST_COMPLETED)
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

    def next_done(self) -> dict[str, Any]:
        ready, _ = self.ray.wait(list(self.refs), num_returns=1)
        ref = ready[0]
        cell = self.refs.pop(ref)
        try:
            return self.ray.get(ref)
        except Exception as exc:  # the task's worker died (RayTaskError / WorkerCrashedError)
            return _lost(cell, exc)

    def close(self) -> None:
        if self.owned:
            self.ray.shutdown()
