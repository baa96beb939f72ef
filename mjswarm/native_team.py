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
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, wait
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


@numba.njit(nogil=True, cache=True)
def next_item(counters: np.ndarray, me: int, n: int) -> int:
    """The next item in 0..n-1 for thread ``me`` of a team with one counter per thread (``counters`` [T]): from its
    own range (the me-th of T equal ranges) while it lasts, then from the next threads' ranges; -1 when none is
    left."""
    t = counters.shape[0]
    for j in range(t):
        r = (me + j) % t
        lo, hi = r * n // t, (r + 1) * n // t
        i = lo + claim(counters.ctypes.data + 8 * r)
        if i < hi:
            return i
    return -1


Loop = Callable[..., None]
"""A compiled loop ``loop(counters, me, *args)`` over n items that runs ``next_item(counters, me, n)`` until it is
-1 (a ``numba.njit(nogil=True)`` function)."""


class NativeTeam:
    """``workers`` threads running a compiled loop together: the caller (thread 0) and ``workers - 1`` helpers,
    each a thread of its own for the team's life, so that thread t's range is always run on the same thread."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self._helpers = [ThreadPoolExecutor(1, thread_name_prefix=f"mjswarm-native-{t}") for t in range(1, workers)]

    def run(self, loop: Loop, *args: Any) -> None:
        """``loop(counters, me, *args)`` on every thread of the team with fresh counters; returns once every thread
        has left it. An error raised in a helper is raised here, after the others finished."""
        counters = np.zeros(self.workers, dtype=np.int64)
        if not self._helpers:
            loop(counters, 0, *args)
            return
        helping = [helper.submit(loop, counters, t, *args) for t, helper in enumerate(self._helpers, start=1)]
        try:
            loop(counters, 0, *args)
        finally:
            wait(helping)  # every thread out of the loop before anything returns or raises
        for future in helping:
            future.result()

    def close(self) -> None:
        for helper in self._helpers:
            helper.shutdown()
        self._helpers = []


SERIAL = NativeTeam(1)
"""The caller alone: a loop's items in order, on the calling thread."""
