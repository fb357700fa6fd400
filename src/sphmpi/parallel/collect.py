"""Particles from every rank on rank 0, in id order: for snapshots and comparisons.

A buffer-based ``Gatherv`` of packed rows; the rows are then put in id order,
so whatever reads them (a snapshot, an error norm, a probe's weighted sum) sees
the same arrays in the same order on any number of ranks.
"""
from __future__ import annotations

import numpy as np

from .pack import Packing

__all__ = ["collect", "id_order"]


def collect(comm, particles, index, fields):
    """``{field: array}`` of the particles ``index`` of every rank, sorted by id, on
    rank 0 (None on the other ranks).  ``id`` is always included."""
    fields = tuple(dict.fromkeys(("id", *fields)))
    packing = Packing(particles, fields)
    rows = comm.gatherv(packing.pack(particles, index))
    if rows is None:
        return None
    ids = np.ascontiguousarray(rows[:, 0]).view(np.int64)
    order = id_order(ids)
    out = {}
    for name, (start, width, dtype) in packing.columns.items():
        block = np.ascontiguousarray(rows[order, start:start + width])
        values = block.view(np.int64) if dtype == np.int64 else block.astype(dtype)
        out[name] = values[:, 0] if particles[name].ndim == 1 else values
    return out


def id_order(ids):
    """argsort of ids; a scatter when they are a dense range (as every set's are)."""
    n = len(ids)
    if n and int(ids.max()) - int(ids.min()) + 1 == n:
        order = np.full(n, -1, dtype=np.int64)
        order[ids - ids.min()] = np.arange(n)
        if order.min() >= 0:   # every slot filled: the ids are unique
            return order
    return np.argsort(ids, kind="stable")
