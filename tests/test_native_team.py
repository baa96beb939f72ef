"""Physics threads sharing a compiled loop: every item runs once, each thread starts on its own range and then helps
with the other ranges, errors reach the caller."""

import threading
import time

import numba
import numpy as np
import pytest

from mjswarm.native_team import SERIAL, NativeTeam, claim, next_item

SLOW = 100_000_000
"""Spins of a slow item: ~0.1-0.5 s, far longer than a thread takes to enter the loop."""


@numba.njit(nogil=True)
def _record(counters: np.ndarray, me: int, entries: np.ndarray, runs: np.ndarray, thread_of: np.ndarray,
            spins: np.ndarray) -> None:
    """Each thread entering counts itself; item k counts its runs and which thread ran it, and spins spins[k]."""
    claim(entries.ctypes.data)
    while True:
        k = next_item(counters, me, runs.shape[0])
        if k < 0:
            break
        runs[k] += 1
        thread_of[k] = me
        x = 0.0
        for i in range(spins[k]):
            x += np.sqrt(float(i))
        runs[k] += 0 if x >= 0 else 1


def _run(team: NativeTeam, spins: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """``_record`` on every thread of the team, which all arrive before any takes an item (a slow item then
    outlasts the others' entry by far more than a loaded host delays a thread)."""
    entries = np.zeros(1, dtype=np.int64)
    runs, thread_of = np.zeros(len(spins), dtype=np.int64), np.full(len(spins), -1, dtype=np.int64)
    arrived = threading.Barrier(team.workers)

    def loop(counters: np.ndarray, me: int, *args) -> None:
        arrived.wait(timeout=60)
        _record(counters, me, *args)

    team.run(loop, entries, runs, thread_of, spins)
    return runs, thread_of, int(entries[0])


@pytest.fixture
def team():
    team = NativeTeam(2)
    _run(team, np.zeros(4, dtype=np.int64))  # compiled, helper thread started
    yield team
    team.close()


def test_every_item_runs_exactly_once_on_one_of_the_threads(team):
    runs, thread_of, entered = _run(team, np.zeros(64, dtype=np.int64))
    assert entered == 2 and (runs == 1).all() and set(thread_of.tolist()) <= {0, 1}


def test_each_thread_takes_the_front_of_its_own_range_first(team):
    """Thread 0 owns items 0-31, thread 1 items 32-63. Both fronts are slow, so neither thread can reach the other's
    range before the other has entered and taken its own front."""
    spins = np.zeros(64, dtype=np.int64)
    spins[[0, 32]] = SLOW
    runs, thread_of, _ = _run(team, spins)
    assert (runs == 1).all() and thread_of[0] == 0 and thread_of[32] == 1


def test_a_thread_done_with_its_own_range_helps_with_the_other(team):
    spins = np.zeros(64, dtype=np.int64)
    spins[:32] = SLOW // 20  # thread 0's range is dear, thread 1's free: thread 1 runs its own, then helps
    runs, thread_of, _ = _run(team, spins)
    assert (runs == 1).all() and (thread_of[32:] == 1).all() and (thread_of[:32] == 1).sum() >= 8


def test_serial_runs_every_item_on_the_caller():
    runs, thread_of, entered = _run(SERIAL, np.zeros(16, dtype=np.int64))
    assert entered == 1 and (runs == 1).all() and (thread_of == 0).all()


def test_an_error_on_a_helper_reaches_the_caller_after_every_thread_left():
    team = NativeTeam(3)
    left = []

    def loop(counters: np.ndarray, me: int) -> None:
        try:
            if threading.current_thread() is not threading.main_thread():
                raise RuntimeError("helper failed")
        finally:
            left.append(threading.current_thread().name)

    try:
        with pytest.raises(RuntimeError, match="helper failed"):
            team.run(loop)
        assert len(left) == 3
    finally:
        team.close()


def test_a_failed_run_leaves_nothing_behind_for_the_next():
    """Errors on the caller and a helper in one run: the caller's is raised, and the next run starts clean."""
    team = NativeTeam(2)

    def failing(counters: np.ndarray, me: int) -> None:
        raise RuntimeError(f"thread {me} failed")

    try:
        with pytest.raises(RuntimeError, match="thread 0 failed"):
            team.run(failing)
        runs, _, entered = _run(team, np.zeros(8, dtype=np.int64))
        assert entered == 2 and (runs == 1).all()
    finally:
        team.close()
    assert not any(helper.is_alive() for helper in team._helpers)


def test_a_started_run_goes_on_while_the_caller_works_and_join_finishes_it(team):
    """start returns at once with the helper taking items, the caller's own range included once the helper's is
    done; join takes what is left on the caller and waits. A run started and not joined is joined by the next."""
    spins = np.zeros(64, dtype=np.int64)
    entries = np.zeros(1, dtype=np.int64)
    runs, thread_of = np.zeros(64, dtype=np.int64), np.full(64, -1, dtype=np.int64)
    team.start(_record, entries, runs, thread_of, spins)
    deadline = time.monotonic() + 60
    while (runs == 0).any() and time.monotonic() < deadline:  # the caller never enters: the helper takes all
        time.sleep(0.001)
    team.join()
    assert (runs == 1).all() and (thread_of == 1).all() and entries[0] == 2
    runs[:] = 0
    team.start(_record, entries, runs, thread_of, spins)
    team.run(_record, entries, np.zeros(8, dtype=np.int64), np.full(8, -1, dtype=np.int64), np.zeros(8, np.int64))
    assert (runs == 1).all()  # joined by the run after it


def test_a_team_needs_a_thread():
    with pytest.raises(ValueError, match="workers must be >= 1"):
        NativeTeam(0)
