"""Dead rollout workers are replaced, not fatal.

A worker of ``env.workers`` (a local process or a Ray actor) that dies mid-iteration - the OOM killer, a lost
node - raises ``WorkerDied``. The trainer drops the iteration in flight (nothing of it reaches the learner or
metrics.csv), ``WorkerRestarts.recover`` starts that shard again with fresh episodes from a seed tied to the
iteration and the restart count (the other shards' episodes go on), and the iteration is collected again. A run
with a restart is therefore not bit-identical to one without; it is reproducible only in that the same deaths
at the same points give the same run. After ``train.max_worker_restarts`` restarts in a row (no iteration
completing in between) the run stops with ``WorkersKeepDying``, its last checkpoint kept.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from mjswarm.envs.core import Observation
from mjswarm.envs.workers import WorkerDied


class WorkersKeepDying(RuntimeError):
    """More restarts in a row than ``train.max_worker_restarts``."""


class WorkerRestarts:
    """Counts restarts (all of them, and in a row) and performs them."""

    def __init__(self, limit: int, seed: int, total: int = 0) -> None:
        self.limit, self.seed = limit, seed
        self.total = total
        """Restarts over the whole run (kept in the checkpoint's counters)."""
        self.in_a_row = 0
        self.this_iteration = 0
        """Restarts since the last iteration completed (the metrics.csv column ``worker_restarts``)."""

    def recover(self, env: Any, exc: WorkerDied, iteration: int, kept: str) -> Observation:
        """Restart the dead shard of ``env``; returns every environment's observation. ``iteration`` is the one
        being collected; ``kept`` says which checkpoint survives if the run has to stop."""
        while True:
            self.in_a_row += 1
            if self.in_a_row > self.limit or not hasattr(env, "restart"):
                raise WorkersKeepDying(
                    f"iteration {iteration}: {exc}; {self.in_a_row - 1} restart(s) in a row before this death, "
                    f"train.max_worker_restarts={self.limit}; stopping ({kept})") from exc
            self.total += 1
            self.this_iteration += 1
            seed = int(np.random.SeedSequence([self.seed, iteration, self.total]).generate_state(1)[0])
            print(f"warning: iteration {iteration}: {exc}; restarting it with fresh episodes (seed {seed}) and "
                  f"collecting the iteration again (restart {self.in_a_row} of at most {self.limit} in a row)",
                  file=sys.stderr, flush=True)
            try:
                return env.restart(exc.shard, seed)
            except WorkerDied as again:  # the new worker died too
                exc = again

    def completed(self) -> int:
        """An iteration finished: returns its restart count and starts the next one's."""
        count, self.this_iteration, self.in_a_row = self.this_iteration, 0, 0
        return count
