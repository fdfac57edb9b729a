"""fricq.parallel: the one worker pool (order, progress, errors, nesting, thread limits)."""

import os

import pytest

from fricq.errors import UsageError
from fricq.parallel import (
    START_METHOD,
    check_jobs,
    default_jobs,
    imap_jobs,
    in_worker,
    map_jobs,
    worker_pool,
)


def _square(x: int) -> int:
    return x * x


def _where(_x: int) -> tuple[int, bool]:
    return os.getpid(), in_worker()


def _nested(_x: int) -> tuple[int, set[int]]:
    # a pool asked for inside a worker runs in that worker
    return os.getpid(), {pid for pid, _ in map_jobs(_where, [1, 2, 3], jobs=2)}


def _blas_threads(_x: int) -> list[int]:
    from threadpoolctl import threadpool_info

    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


def _fail(x: int) -> int:
    if x == 3:
        msg = "three"
        raise ValueError(msg)
    return x


def test_results_come_back_in_input_order_with_progress():
    seen = []
    got = map_jobs(_square, list(range(12)), jobs=2, progress=lambda d, n: seen.append((d, n)))
    assert got == [x * x for x in range(12)]
    assert seen == [(k, 12) for k in range(1, 13)]


def test_jobs_1_and_single_items_run_in_this_process():
    me = os.getpid()
    assert {pid for pid, _ in map_jobs(_where, [1, 2, 3], jobs=1)} == {me}
    assert map_jobs(_where, [1], jobs=4) == [(me, in_worker())]


def test_workers_are_other_processes_that_know_it_and_never_nest_a_pool():
    rows = map_jobs(_where, list(range(4)), jobs=2)
    assert all(pid != os.getpid() and flag for pid, flag in rows)
    for worker, inner in map_jobs(_nested, [0, 1], jobs=2):
        assert worker != os.getpid() and inner == {worker}


def test_a_worker_runs_blas_single_threaded():
    for counts in map_jobs(_blas_threads, [0, 1], jobs=2):
        assert all(c == 1 for c in counts)


def test_an_error_in_a_worker_is_raised_unchanged():
    with pytest.raises(ValueError, match="three"):
        map_jobs(_fail, [1, 2, 3, 4], jobs=2)
    with pytest.raises(ValueError, match="three"):
        dict(imap_jobs(_fail, [1, 2, 3, 4], jobs=1))


def test_threads_take_closures():
    offset = 10
    assert map_jobs(lambda x: x + offset, [1, 2, 3], jobs=2, threads=True) == [11, 12, 13]


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_jobs_must_be_a_whole_number_of_at_least_one(bad):
    with pytest.raises(UsageError, match="--jobs: must be a whole number >= 1"):
        check_jobs(bad)
    with pytest.raises(UsageError):
        map_jobs(_square, [1, 2], jobs=bad)


def test_the_pool_policy():
    assert default_jobs() >= 1
    assert START_METHOD == ("fork" if os.uname().sysname == "Linux" else "spawn")
    with worker_pool(2) as pool:
        assert list(pool.map(_square, [1, 2, 3])) == [1, 4, 9]
