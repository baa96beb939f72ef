"""Graceful preemption: SIGTERM (Slurm, Kubernetes), SIGINT (Ctrl-C) and SIGUSR1 (Slurm's ``--signal``) ask a
training to stop at the end of the iteration in flight, where the learner, the environments and metrics.csv
agree; the trainer then writes ``last.pt`` for that iteration and raises ``Preempted``. A second signal of the
same kind acts at once (the handler that was there before).

The iteration boundary is the only point a bit-identical resume can start from (a half-collected rollout is not
in any checkpoint), so a signal costs at most one iteration's wall time before the process exits.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGUSR1)
"""The signals that stop a training gracefully."""


def exit_status(signum: int) -> int:
    """The documented exit status of a run stopped by ``signum``: 128 + its number, as a shell reports a process
    that signal ended (143 for SIGTERM, 130 for SIGINT, 138 for SIGUSR1), after the checkpoint is written."""
    return 128 + signum


class Preempted(Exception):
    """A signal stopped training at an iteration boundary; ``last.pt`` holds that iteration."""

    def __init__(self, signum: int, iteration: int, checkpoint: str) -> None:
        self.signum, self.iteration, self.checkpoint = signum, iteration, checkpoint
        name = signal.Signals(signum).name
        super().__init__(f"{name}: stopped after iteration {iteration}; {checkpoint} holds it (resume with --resume)")


class StopRequest:
    """Set by the first of ``SIGNALS`` to arrive; the training loop polls it once per iteration."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __bool__(self) -> bool:
        return self.signum is not None


@contextmanager
def stop_on_signals() -> Iterator[StopRequest]:
    """Catch ``SIGNALS`` for the duration of the block (main thread only: elsewhere Python cannot install
    handlers, and the request never fires); the previous handlers come back afterwards."""
    request = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield request
        return
    previous = {sig: signal.getsignal(sig) for sig in SIGNALS}

    def handler(signum: int, frame: FrameType | None) -> None:
        if request.signum == signum:  # asked twice: do what the process did before
            signal.signal(signum, previous[signum])
            signal.raise_signal(signum)
            return
        request.signum = request.signum or signum
        print(f"{signal.Signals(signum).name} received: finishing the iteration in flight, then writing its "
              "checkpoint (send it again to stop at once)", file=sys.stderr, flush=True)

    for sig in SIGNALS:
        signal.signal(sig, handler)
    try:
        yield request
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
