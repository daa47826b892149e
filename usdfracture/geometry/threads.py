"""Array work in cache-sized pieces, run on every core.

A NumPy expression over millions of rows streams each temporary through memory; cut into pieces
of some ten thousand rows, the temporaries stay in cache and are reused (figures:
docs/benchmarks.md). The pieces run in threads, since NumPy's loops release the GIL.

Results are bit-identical to the whole computation for any piece size and core count: each piece
computes exactly what the whole computes for its rows, and pieces are joined in order.
"""
from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import numpy as np

_PREFIX = "usdfracture-piece"
_pool: ThreadPoolExecutor | None = None


def cores() -> int:
    """The cores this process may run on (its affinity where the OS reports one)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def ranges(n: int, rows: int) -> list[tuple[int, int]]:
    """(start, stop) pieces of range(n) of about ``rows`` rows each (one piece for n <= rows)."""
    k = max(1, -(-n // max(1, rows)))
    bounds = [i * n // k for i in range(k + 1)]
    return list(zip(bounds[:-1], bounds[1:]))


def polygon_ranges(offsets: np.ndarray, slots: int) -> list[tuple[int, int]]:
    """Pieces of the polygons of a CSR list (``offsets`` (f + 1,)) of about ``slots`` corners each."""
    f = len(offsets) - 1
    starts = [start for start, _ in ranges(int(offsets[-1]), slots)[1:]]
    bounds = np.unique(np.concatenate([[0], np.searchsorted(offsets, starts), [f]]))
    return list(zip(bounds[:-1].tolist(), bounds[1:].tolist()))


def map_ranges(func: Callable[[int, int], object], pieces: list[tuple[int, int]]) -> list:
    """``[func(start, stop) for each piece]`` in order, in threads when there are several pieces
    (in the calling thread when that is one of the pool's own: a piece that maps pieces of its own
    must not wait for threads that are all waiting for it)."""
    global _pool
    if len(pieces) == 1 or cores() == 1 or threading.current_thread().name.startswith(_PREFIX):
        return [func(a, b) for a, b in pieces]
    if _pool is None:
        _pool = ThreadPoolExecutor(max_workers=cores(), thread_name_prefix=_PREFIX)
    return list(_pool.map(lambda piece: func(*piece), pieces))


def join_csr(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate CSR lists (offsets (f_k + 1,), values (m_k,)) into one."""
    if len(parts) == 1:
        return parts[0]
    shift = np.cumsum([0] + [int(o[-1]) for o, _ in parts[:-1]])
    offsets = np.concatenate([parts[0][0][:1]] + [o[1:] + s for (o, _), s in zip(parts, shift)])
    return offsets, np.concatenate([v for _, v in parts])
