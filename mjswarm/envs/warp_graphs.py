"""Chunks of physics steps recorded once as Warp graphs and replayed (``env.mujoco.graph_capture``).

A guidance step of the warp backend runs 50 physics steps (slide) or 15 control periods of 10 (diffdrive), and each
``mjw.step`` is some hundred kernel launches: from Python, on a CPU, launching costs more than the kernels. Warp
records a chunk's launches once (``wp.ScopedCapture``: a CUDA graph on a GPU, Warp's C++ replay of the recorded
launches on a CPU) and replays them with one call, the same kernels on the same arrays in the same order, so the
result is bit-identical to launching them one by one. Everything a recorded chunk does must be a Warp launch on
arrays that stay in place (``assign`` into them, never rebind them): torch operations would run once, while
recording, and never again.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


class RecordedChunks:
    """``run(k)`` runs ``steps(k)``: launched one by one the first time a chunk size is seen (which loads the
    kernels the recording needs), recorded as a graph the second time, replayed from then on; always one by one
    where ``enabled`` is false."""

    def __init__(self, wp: Any, steps: Callable[[int], None], device: Any, enabled: bool = True) -> None:
        self._wp, self._steps, self._device, self.enabled = wp, steps, device, enabled
        self._graphs: dict[int, Any] = {}
        self._seen: set[int] = set()

    def run(self, k: int) -> None:
        graph = self._graphs.get(k)
        if graph is not None:
            self._wp.capture_launch(graph)
            return
        if not self.enabled or k not in self._seen:
            self._seen.add(k)
            self._steps(k)
            return
        with self._wp.ScopedCapture(device=self._device) as capture:
            self._steps(k)  # recorded, not run
        self._graphs[k] = capture.graph
        self._wp.capture_launch(capture.graph)

    @property
    def recorded(self) -> list[int]:
        """The chunk sizes recorded so far."""
        return sorted(self._graphs)
