"""workers: chunks that cover the input, and forked jobs whose results come back in order."""

from __future__ import annotations

import os

import pytest

from autocomplete3d.workers import can_fork, map_in_order, split, usable_cpus


@pytest.mark.parametrize("n", [0, 1, 5, 31, 32, 100, 257, 600, 1000])
@pytest.mark.parametrize("workers", [1, 2, 3])
def test_split_covers_the_input_in_order(n, workers):
    bounds = split(n, workers, most=256, least=16)
    flat = [i for a, b in bounds for i in range(a, b)]
    assert flat == list(range(n))
    sizes = [b - a for a, b in bounds]
    assert all(0 < s <= 256 for s in sizes)
    if sizes:
        assert max(sizes) - min(sizes) <= 1  # the same share for each


def test_split_gives_each_worker_a_share_unless_too_small():
    assert split(100, 1, most=256) == [(0, 100)]
    assert split(600, 1, most=256) == [(0, 200), (200, 400), (400, 600)]
    assert split(100, 2, most=256, least=16) == [(0, 50), (50, 100)]
    assert len(split(600, 2, most=256)) == 4  # 3 chunks of 256 would leave a worker idle
    assert split(20, 2, most=256, least=16) == [(0, 20)]  # two chunks of 10 are dearer
    assert len(split(40, 3, most=256, least=16)) == 2


@pytest.mark.parametrize("args", [(-1, 1, 1), (1, 0, 1), (1, 1, 0)])
def test_split_rejects_bad_arguments(args):
    with pytest.raises(ValueError):
        split(*args)


def test_usable_cpus_is_positive():
    assert usable_cpus() >= 1


needs_fork = pytest.mark.skipif(not can_fork(), reason="no fork start method")


@needs_fork
def test_forked_results_equal_in_process_results_in_order():
    offset = 1000  # a closure: inherited by the workers, never pickled

    def job(item: int) -> tuple[int, int]:
        return item + offset, os.getpid()

    items = list(range(12))
    here = list(map_in_order(job, items, workers=1))
    forked = list(map_in_order(job, items, workers=2))
    assert [r for r, _ in forked] == [r for r, _ in here] == [i + 1000 for i in items]
    assert {pid for _, pid in here} == {os.getpid()}
    assert os.getpid() not in {pid for _, pid in forked}


@needs_fork
def test_a_workers_exception_is_raised_in_the_caller():
    def job(item: int) -> int:
        if item == 3:
            raise ValueError("item 3 is bad")
        return item

    with pytest.raises(ValueError, match="item 3 is bad"):
        list(map_in_order(job, list(range(6)), workers=2))


def test_one_item_runs_in_this_process():
    assert list(map_in_order(lambda _: os.getpid(), [0], workers=4)) == [os.getpid()]


def test_keep_heap_asks_glibc_and_leaves_results_alone():
    import sys

    from autocomplete3d.workers import keep_heap

    kept = keep_heap(16 << 20)
    assert isinstance(kept, bool)
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None).mallopt  # noqa: B018
        except AttributeError:  # a libc without mallopt (musl)
            return
        assert kept  # glibc takes M_TOP_PAD
    assert list(map_in_order(abs, [-1, 2, -3], workers=2)) == [1, 2, 3]
