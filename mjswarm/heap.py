"""Handing freed heap memory back to the operating system (glibc's ``malloc_trim``).

A training on MuJoCo compiles a model per environment and episode on rich layouts, and allocates and frees
large numpy and torch buffers, some of them in physics threads; glibc keeps what is freed in its arenas,
fragmented, so resident memory climbed without any live object behind it: a serial slide-rover training
(configs/mujoco/slide.yaml) went 742 -> 1075 MiB over 40 iterations, and stayed at 720 MiB with
``malloc_trim(0)`` after every iteration (scripts/soak.py watches this). It is called at the natural
boundaries: after each training iteration, and in a rollout worker after a step that ended episodes.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
from functools import cache


@cache
def _malloc_trim() -> ctypes._CFuncPtr | None:
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return libc.malloc_trim  # glibc only: musl has no malloc_trim
    except (OSError, AttributeError):
        return None


def release_free_memory() -> bool:
    """Return the free memory of every malloc arena to the OS; False where the C library cannot (not glibc).
    Costs about a millisecond; live allocations are untouched."""
    trim = _malloc_trim()
    if trim is None:
        return False
    trim(0)
    return True
