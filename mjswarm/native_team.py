"""Threads that run one compiled, GIL-free loop together, each taking the loop's items from shared atomic counters.

The MuJoCo backend's physics threads used to run a whole guidance step (and then a LIDAR scan) each over its own
slice of the worlds, handing items to one another through a Python condition variable. Every item then took the
GIL twice, and the threads' Python ran in step with each other, so most of it serialised. Here the caller keeps
all the Python of a step (batched over every world, as on one thread) and only the native loops run on the team:
each thread enters the same numba loop and takes item after item (``next_item``) until none is left.

Thread t owns the t-th of ``workers`` equal ranges of the items and takes from its own range first, so a world is
stepped and cast by the same thread step after step and its MjData can stay in that core's cache; a thread done
with its own range takes the next items of the others', so none waits idle for a dearer range. Taking is an atomic
fetch-and-add (``claim``): no item needs the GIL.

Each item writes only its own rows, so which thread ran it changes nothing: the results are bit for bit those of
one thread (``tests/test_mujoco_physics.py``). Items must not share mutable native state (e.g. one MjData, whose
stack ``mj_multiRay`` uses), which is why an item is a whole world.

numba's on-disk cache of a loop does not notice a change to ``next_item`` in this file: a change here must touch
the files of the loops that call it (``envs/mujoco/native_steps.py``, ``sensing/native_rays.py``).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic


@intrinsic
def claim(typingctx, address):
    """The value of the int64 counter at ``address`` before an atomic increment by one. Relaxed order: items are
    independent, and the team's join orders their writes."""
    def codegen(context, builder, signature, args):
        counter = builder.inttoptr(args[0], ir.PointerType(ir.IntType(64)))
        return builder.atomic_rmw("add", counter, ir.Constant(ir.IntType(64), 1), "monotonic")

    return types.int64(address), codegen


LINE = 8
"""int64 counters per cache line: each thread's counter has a line of its own, so the threads' claims never contend
for one (false sharing)."""


@numba.njit(nogil=True, cache=True)
def next_item(counters: np.ndarray, me: int, n: int) -> int:
    """The next item in 0..n-1 for thread ``me`` of a team with one counter per thread (``counters`` [T * LINE],
    thread r's at r * LINE): from its own range (the me-th of T equal ranges) while it lasts, then from the next
    threads' ranges; -1 when none is left."""
    t = counters.shape[0] // LINE
    for j in range(t):
        r = (me + j) % t
        lo, hi = r * n // t, (r + 1) * n // t
        i = lo + claim(counters.ctypes.data + 8 * LINE * r)
        if i < hi:
            return i
    return -1


Loop = Callable[..., None]
"""A compiled loop ``loop(counters, me, *args)`` over n items that runs ``next_item(counters, me, n)`` until it is
-1 (a ``numba.njit(nogil=True)`` function)."""


class NativeTeam:
    """``workers`` threads running a compiled loop together: the caller (thread 0) and ``workers - 1`` helpers,
    each a thread of its own for the team's life, so that thread t's range is always run on the same thread.

    A run hands each helper its task through two locks of its own (``go`` released by the caller, ``done`` by the
    helper): a handoff of ~15-25 us where a thread pool's futures took ~50-70 us (on this 2-core VM, idle), paid
    twice per env step. One caller at a time."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self._task: tuple[Loop, np.ndarray, tuple, bool] | None = None
        """What the helpers run next (None: stop), and whether the caller waits for them to enter it."""
        self._started: tuple[Loop, np.ndarray, tuple] | None = None
        """The run ``start`` began and ``join`` has not finished."""
        self._errors: list[BaseException | None] = [None] * (workers - 1)
        self._go = [threading.Lock() for _ in range(workers - 1)]
        self._done = [threading.Lock() for _ in range(workers - 1)]
        self._entered = [threading.Lock() for _ in range(workers - 1)]
        for lock in (*self._go, *self._done, *self._entered):
            lock.acquire()  # held: a helper waits on its go, the caller on its done (and entered)
        self._helpers = [threading.Thread(target=self._serve, args=(t,), name=f"mjswarm-native-{t}", daemon=True)
                         for t in range(1, workers)]
        for helper in self._helpers:
            helper.start()

    def _serve(self, t: int) -> None:
        """Helper t: run each task handed over until the task is None (``close``)."""
        go, done, entered = self._go[t - 1], self._done[t - 1], self._entered[t - 1]
        while True:
            go.acquire()
            task = self._task
            if task is None:
                done.release()
                return
            loop, counters, args, started = task
            if started:
                entered.release()  # the caller goes on once this thread is in the loop: it holds the GIL till then
            try:
                loop(counters, t, *args)
            except BaseException as error:  # raised on the caller's thread
                self._errors[t - 1] = error
            done.release()

    def run(self, loop: Loop, *args: Any) -> None:
        """``loop(counters, me, *args)`` on every thread of the team with fresh counters; returns once every thread
        has left it. An error raised in a helper is raised here, after the others finished."""
        if not self._helpers:  # nothing is ever left started on a team without helpers
            loop(np.zeros(LINE, dtype=np.int64), 0, *args)
            return
        self._begin(loop, args, started=False)
        self.join()

    def start(self, loop: Loop, *args: Any) -> None:
        """Start ``run`` on the helpers only and return once they are in the loop: the caller's Python goes on while
        they take items (its own range's too, once theirs are done), and ``join`` enters the loop on the caller for
        what is left and waits. (Returning before the helpers took the GIL to enter would let the caller's Python
        hold it up to the interpreter's switch interval, 5 ms, and the helpers start no sooner than ``join``.) A
        run still started is joined first (so is one before ``run`` or ``close``). Without helpers the loop runs
        here at once (the team keeps no state: ``SERIAL`` is shared)."""
        if not self._helpers:
            loop(np.zeros(LINE, dtype=np.int64), 0, *args)
            return
        self._begin(loop, args, started=True)
        for entered in self._entered:
            entered.acquire()

    def _begin(self, loop: Loop, args: tuple, started: bool) -> None:
        """Hand ``loop`` to the helpers (``started``: they let the caller know once they are in it)."""
        self.join()
        counters = np.zeros(self.workers * LINE, dtype=np.int64)
        self._started = (loop, counters, args)
        self._task = (loop, counters, args, started)
        for go in self._go:
            go.release()

    def join(self) -> None:
        """Finish the started run (nothing if none is): the caller takes the items left, then waits for every
        helper to leave the loop; a helper's error is raised here."""
        if self._started is None:
            return
        (loop, counters, args), self._started = self._started, None
        try:
            loop(counters, 0, *args)
        finally:
            for done in self._done:  # every thread out of the loop before anything returns or raises
                done.acquire()
            self._task = None
            errors, self._errors = self._errors, [None] * len(self._helpers)
        for error in errors:
            if error is not None:
                raise error

    def close(self) -> None:
        """Stop the helpers (the team then runs loops on the caller alone)."""
        try:
            self.join()
        finally:
            self._task = None
            for go, done in zip(self._go, self._done, strict=True):
                go.release()
                done.acquire()
            for helper in self._helpers:
                helper.join()
            self._helpers, self._go, self._done = [], [], []


SERIAL = NativeTeam(1)
"""The caller alone: a loop's items in order, on the calling thread."""
