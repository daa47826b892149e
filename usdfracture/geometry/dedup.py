"""Distinct rows per owner, fast: the indexed primvars of every shard at once, and the float32 points
that coincide (a leaf: imports only numpy)."""
from __future__ import annotations

import numpy as np


def row_hash(bits: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """(r,) uint64 hash of rows ``bits`` (r, k) uint64 and their ``owner`` (r,) (splitmix-style)."""
    key = owner.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
    with np.errstate(over="ignore"):
        for j in range(bits.shape[1]):
            key = (key ^ bits[:, j]) * np.uint64(0xBF58476D1CE4E5B9)
            key ^= key >> np.uint64(31)
    return key


def indexed(values: np.ndarray, owner: np.ndarray, n: int, hash_rows=row_hash):
    """(distinct values (v, k) grouped by owner, start (n + 1,), index (r,) of each row in its owner's
    values): the rows of ``values`` (r, k) float32 owned by ``owner`` (r,) (sorted), each distinct row
    of an owner stored once (barring hash collisions; -0.0 and 0.0 are one), in the order it first comes.

    Rows are sorted by a hash of their bits and owner (``hash_rows``) packed with their index into
    one integer, so one ``np.sort`` does the work (several times faster than ``np.unique``'s
    argsort); runs of bit-identical rows in that order share a value. A hash collision can only
    split a value's rows into two runs (the value stored twice), never join different values."""
    values = np.ascontiguousarray(values, dtype=np.float32) + np.float32(0.0)  # -0.0 becomes +0.0: one value
    r = len(values)
    bits = values.view(np.uint32).astype(np.uint64)
    index_bits = max(1, int(r).bit_length())
    key = hash_rows(bits, owner) >> np.uint64(index_bits)
    packed = np.sort((key << np.uint64(index_bits)) | np.arange(r, dtype=np.uint64))
    order = (packed & np.uint64((1 << index_bits) - 1)).astype(np.int64)
    words = [bits[:, j] << np.uint64(32) | bits[:, j + 1] for j in range(0, bits.shape[1] - 1, 2)]
    if bits.shape[1] % 2:
        words.append(bits[:, -1])
    new = np.zeros(r, bool)
    new[:1] = True
    for word in [*words, owner]:  # a row starts a run where any word or its owner changes
        w = np.take(word, order)
        new[1:] |= w[1:] != w[:-1]
    run = np.cumsum(new) - 1  # run of each sorted row
    firsts = order[new]  # each run's first row (its smallest index)
    is_first = np.zeros(r, bool)
    is_first[firsts] = True
    rank = (np.cumsum(is_first) - 1)[firsts]  # runs numbered by their first row: by owner, then first seen
    row_value = np.empty(r, np.int64)
    row_value[order] = rank[run]
    firsts_in_order = np.flatnonzero(is_first)
    start = np.searchsorted(owner[firsts_in_order], np.arange(n + 1))
    local = row_value - start[owner]
    return values[firsts_in_order], start, local.astype(np.int32)
