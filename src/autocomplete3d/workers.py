"""Independent jobs spread over worker processes, results in input order.

The commands that work through many files use this to keep every core busy. Workers are
forked from the caller, so what it has loaded (the classifier and its ONNX session) is
shared: the model loads once per process tree, never once per worker or per file. Where
``fork`` is not available, everything runs in the calling process.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any

#: The job of this worker process, set once when the pool forks it (see :func:`map_in_order`).
_JOB: Callable[[Any], Any] | None = None


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask where the OS has one), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


#: Spare memory the C allocator keeps at the top of its heap once :func:`keep_heap` is called.
HEAP_PAD_BYTES = 64 << 20


def keep_heap(pad_bytes: int = HEAP_PAD_BYTES) -> bool:
    """Ask glibc's allocator to keep ``pad_bytes`` spare at the top of its heap (M_TOP_PAD),
    for this process and those it forks; False where there is no such allocator.

    Batch work in NumPy allocates and frees large temporaries thousands of times per second;
    by default the heap gives the memory back to the kernel and takes it again each time,
    and the kernel zeroes a fresh page on every first touch (about 500 page faults per log
    of ``predict`` in a forked worker, 0.6-0.9 ms of system time). With the pad kept, the
    pages are reused (about 130 faults per log). The cost is up to ``pad_bytes`` of memory
    held per process.
    """
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # not glibc
        return False
    m_top_pad = -2
    return bool(mallopt(m_top_pad, int(pad_bytes)))


def can_fork() -> bool:
    """True where worker processes can be forked (they then share the caller's memory)."""
    return hasattr(os, "fork")


def split(n: int, workers: int, most: int, least: int = 1) -> list[tuple[int, int]]:
    """``(start, stop)`` of consecutive chunks covering ``range(n)``, for ``workers`` processes.

    One process: chunks of ``most``. Several: as few chunks as ``most`` allows, rounded up
    to a multiple of ``workers`` so each gets the same share, and of near-equal sizes; but
    never smaller than ``least`` (batching makes very small chunks dear).
    """
    if n < 0 or workers < 1 or most < 1 or least < 1:
        raise ValueError(f"need n >= 0 and workers, most, least >= 1; got {n}, {workers}, {most}, {least}")
    if n == 0:
        return []
    if workers == 1:
        count = math.ceil(n / most)
    else:
        count = workers * math.ceil(math.ceil(n / most) / workers)
        count = max(1, min(count, n // least))
    size, extra = divmod(n, count)
    bounds, start = [], 0
    for i in range(count):
        stop = start + size + (i < extra)
        bounds.append((start, stop))
        start = stop
    return bounds


def _set_job(job: Callable[[Any], Any]) -> None:
    global _JOB
    _JOB = job


def _run_job(item: Any) -> Any:
    return _JOB(item)


def map_in_order(job: Callable[[Any], Any], items: Sequence, workers: int = 1) -> Iterator:
    """``job(item)`` of every item, yielded in input order as soon as each is done.

    With ``workers > 1`` (and more than one item, where ``fork`` exists) the items are
    handed out to that many forked processes; ``job`` itself is inherited, not pickled, so
    it may be a closure, but its results are pickled back. An exception raised by ``job``
    is raised here. Otherwise the jobs run one after another in this process.
    """
    workers = min(int(workers), len(items))
    if workers <= 1 or not can_fork():
        yield from map(job, items)
        return
    # A worker that exits normally flushes the stdio buffers it inherited: empty them first,
    # or text printed before the fork could appear once per worker.
    sys.stdout.flush()
    sys.stderr.flush()
    import multiprocessing  # here: tens of ms of imports a one-process run does not need

    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(workers, initializer=_set_job, initargs=(job,)) as pool:
        yield from pool.imap(_run_job, items)
