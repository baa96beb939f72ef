"""Work sharing between physics threads: every item runs once, a slow owner gets help, errors reach the owner."""

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from mjswarm.work_sharing import WorkSharing


def _run_batches(sharing: WorkSharing, sizes: list[int], cost) -> dict[tuple[int, int], list[str]]:
    """Each of len(sizes) threads runs its own batch; returns who ran each (owner, item)."""
    ran: dict[tuple[int, int], list[str]] = {}
    lock = threading.Lock()
    start = threading.Barrier(len(sizes))

    def owner(o: int) -> None:
        def item(k: int) -> None:
            time.sleep(cost(o, k))
            with lock:
                ran.setdefault((o, k), []).append(threading.current_thread().name)

        start.wait()
        sharing.run(item, sizes[o])

    with ThreadPoolExecutor(len(sizes)) as pool:
        list(pool.map(owner, range(len(sizes))))
    return ran


def test_every_item_runs_exactly_once_and_a_slow_batch_gets_help():
    sharing = WorkSharing()
    published = threading.Event()

    def cost(o: int, k: int) -> float:
        """Owner 0's items are slow, owner 1's quick (once owner 0's batch is open): owner 1 must take some of
        owner 0's, from the back."""
        if o == 0:
            published.set()
            return 0.02
        assert published.wait(5)
        return 0.0

    ran = _run_batches(sharing, [8, 8], cost)
    assert sorted(ran) == [(o, k) for o in range(2) for k in range(8)]
    assert all(len(threads) == 1 for threads in ran.values())
    owners = {ran[(0, 0)][0], ran[(1, 0)][0]}
    assert len(owners) == 2
    helped = [k for k in range(8) if ran[(0, k)][0] != ran[(0, 0)][0]]
    assert helped and helped == list(range(8 - len(helped), 8))  # taken from the back


def test_run_returns_only_after_its_helped_items_finished():
    sharing = WorkSharing()
    finished: list[int] = []
    helping, published = threading.Event(), threading.Event()

    def owner(o: int) -> None:
        def item(k: int) -> None:
            if k == 0:  # the owner stays in its first item until the helper holds the second
                published.set()
                assert helping.wait(5)
            else:
                helping.set()
                time.sleep(0.05)
            finished.append(k)

        if o == 1:
            assert published.wait(5)
        sharing.run(item, 2 if o == 0 else 0)
        if o == 0:
            assert sorted(finished) == [0, 1]

    with ThreadPoolExecutor(2) as pool:
        list(pool.map(owner, range(2)))
    assert finished == [0, 1]


def test_an_error_in_a_helped_item_is_raised_in_its_owner():
    sharing = WorkSharing()
    errors: list[tuple[int, BaseException]] = []
    failed_on: list[str] = []
    published = threading.Event()

    def owner(o: int) -> None:
        def item(k: int) -> None:
            published.set()
            if k == 5:  # the back item: the helper's
                failed_on.append(threading.current_thread().name)
                raise RuntimeError("world 5 failed")
            time.sleep(0.02)

        if o == 1:
            assert published.wait(5)
        try:
            sharing.run(item, 6 if o == 0 else 0)
        except RuntimeError as error:
            errors.append((o, error))
        return threading.current_thread().name

    with ThreadPoolExecutor(2) as pool:
        names = list(pool.map(owner, range(2)))
    assert [(o, str(e)) for o, e in errors] == [(0, "world 5 failed")]
    assert failed_on == [names[1]]


@pytest.mark.parametrize("sizes", [[0], [3], [0, 0], [5, 0, 2]])
def test_single_and_empty_batches(sizes):
    ran = _run_batches(WorkSharing(), sizes, lambda o, k: 0.0)
    assert sorted(ran) == [(o, k) for o, n in enumerate(sizes) for k in range(n)]
