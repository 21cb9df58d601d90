"""Serial compiled kernels that release the GIL, run on a few threads at once.

A ``parallel=True`` numba kernel compiles several times slower than the same loops written
serially, and the compile is what the first run of a scene waits for.  The transport's kernels
are therefore serial and ``nogil``; the functions below share their work out over
:func:`thread_count` threads of one persistent pool, the calling thread taking a share itself.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numba

_pools: dict = {}


def thread_count() -> int:
    """Threads the kernels use: numba's thread count (``NUMBA_NUM_THREADS``, default one per
    CPU)."""
    return max(1, int(numba.get_num_threads()))


def _pool(workers: int) -> ThreadPoolExecutor:
    pool = _pools.get(workers)
    if pool is None:
        pool = _pools[workers] = ThreadPoolExecutor(max_workers=workers,
                                                    thread_name_prefix="cordis-kernel")
    return pool


def _run(calls: list) -> list:
    """Run ``(kernel, args)`` calls, the first in this thread and the others on the pool;
    their results in order (the first exception raised, once all have finished)."""
    if len(calls) == 1:
        kernel, args = calls[0]
        return [kernel(*args)]
    futures = [_pool(len(calls) - 1).submit(kernel, *args) for kernel, args in calls[1:]]
    try:
        kernel, args = calls[0]
        first = kernel(*args)
    finally:
        rest = [f.exception() or f.result() for f in futures]
    for r in rest:
        if isinstance(r, BaseException):
            raise r
    return [first, *rest]


def run_strided(kernel, items: int, args: tuple) -> list:
    """``kernel(first, stride, *args)`` on each thread ``first`` of ``stride`` threads (items
    ``first, first + stride, ...``: interleaved, so uneven items still share out evenly)."""
    threads = max(1, min(thread_count(), items))
    return _run([(kernel, (t, threads, *args)) for t in range(threads)])


def run_blocks(kernel, rows: int, args: tuple, minimum: int = 1 << 16) -> list:
    """``kernel(lo, hi, *args)`` on contiguous row ranges, one per thread (a single range when
    ``rows`` is below ``minimum`` per thread: the hand-over costs tens of microseconds)."""
    threads = max(1, min(thread_count(), rows // max(1, minimum)))
    edges = [rows * t // threads for t in range(threads + 1)]
    return _run([(kernel, (edges[t], edges[t + 1], *args)) for t in range(threads)])
