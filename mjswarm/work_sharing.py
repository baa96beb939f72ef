"""Threads that each own a batch of native work and help one another finish: dynamic balance, static ownership.

The MuJoCo backend's physics threads each run a whole guidance step (and then a LIDAR scan) over their own slice
of the worlds, so that one thread's Python overlaps the other's GIL-free native calls. The slices are equal in
worlds but not in time: contacts make one world's physics steps dearer than another's, and per step the two
threads' slices differed by ~12% (the slower one's time over the mean), which the other thread spent idle at the
step's end. Here each thread publishes its batch of items (one world's chunk of physics steps, one world's
casts) and runs them from the front; a thread done with its own takes items from the back of a batch still open,
so the threads finish together. Each item writes only its own world's rows, so which thread ran it changes
nothing: the results are bit for bit those of one thread.
"""

from __future__ import annotations

import threading
from collections.abc import Callable


class _Batch:
    """One thread's items 0..n-1: taken from the front by their owner, from the back by helpers."""

    def __init__(self, run: Callable[[int], None], n: int) -> None:
        self.run, self.front, self.back, self.unfinished = run, 0, n, n
        self.error: BaseException | None = None


class WorkSharing:
    """Shared by the threads of one pool; ``run`` is called by each of them at the same phase of a step."""

    def __init__(self) -> None:
        self._changed = threading.Condition()
        self._open: list[_Batch] = []
        """Batches with items not yet taken."""

    def run(self, item: Callable[[int], None], n: int) -> None:
        """Run ``item(k)`` for k in 0..n-1 (the caller's own items, on its thread or a helper's); then help the
        other batches open, then return once every one of the caller's items finished. An item that raised
        raises here, in its owner's thread."""
        batch = _Batch(item, n)
        with self._changed:
            if n:
                self._open.append(batch)
        while (k := self._take(batch, front=True)) is not None:
            self._finish(batch, k)
        while (other := self._take_any()) is not None:
            self._finish(*other)
        with self._changed:
            self._changed.wait_for(lambda: batch.unfinished == 0)
        if batch.error is not None:
            raise batch.error

    def _take(self, batch: _Batch, front: bool) -> int | None:
        with self._changed:
            if batch.front == batch.back:
                return None
            if front:
                batch.front += 1
                k = batch.front - 1
            else:
                batch.back -= 1
                k = batch.back
            if batch.front == batch.back:
                self._open.remove(batch)
            return k

    def _take_any(self) -> tuple[_Batch, int] | None:
        with self._changed:
            for batch in self._open:
                k = self._take(batch, front=False)  # re-entrant: a Condition wraps an RLock
                if k is not None:
                    return batch, k
            return None

    def _finish(self, batch: _Batch, k: int) -> None:
        try:
            batch.run(k)
        except BaseException as error:  # noqa: BLE001 - handed to the batch's owner
            batch.error = batch.error or error
        with self._changed:
            batch.unfinished -= 1
            if batch.unfinished == 0:
                self._changed.notify_all()
