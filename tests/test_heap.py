"""release_free_memory gives memory that glibc kept after free() back to the OS (what kept the soak's RSS flat)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from mjswarm.heap import release_free_memory


def rss_mib() -> float:
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc_trim")
def test_freed_heap_goes_back_to_the_os():
    # 3,000 blocks of 64 KiB (under glibc's mmap threshold: they live on the heap), all freed but the
    # last, which pins the top of the heap so that free() alone cannot shrink it.
    blocks = [np.ones(8192) for _ in range(3000)]
    pin = blocks[-1]
    del blocks
    before = rss_mib()
    assert release_free_memory()
    after = rss_mib()
    assert before - after > 100, (before, after)  # ~190 MiB were held
    assert pin.sum() == 8192
