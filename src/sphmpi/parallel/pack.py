"""Packing particle fields into contiguous float64 rows for the buffer-based MPI calls.

One row per particle, one column per scalar field and ``dim`` columns per vector
field.  Integer fields travel bit for bit: ``int64`` ids are reinterpreted as
float64 (a view, no conversion), narrower integers (``kind``, ``nbrs``) are
converted, which is exact.  Nothing here knows of MPI or physics.
"""
from __future__ import annotations

import numpy as np

__all__ = ["Packing", "POSITIONS"]

#: Fields that hold positions: a periodic image's copy is shifted by whole periods.
POSITIONS = ("x", "x_build")


class Packing:
    """The column layout of ``fields`` of a :class:`~sphmpi.fields.ParticleSet`."""

    def __init__(self, particles, fields):
        self.fields = tuple(fields)
        self.columns = {}
        start = 0
        for name in self.fields:
            a = particles[name]
            width = 1 if a.ndim == 1 else a.shape[1]
            self.columns[name] = (start, width, a.dtype)
            start += width
        self.width = start

    def pack(self, particles, index, shift=None):
        """Rows of the particles ``index``; ``shift`` (n, dim) is added to the positions."""
        rows = np.empty((len(index), self.width))
        for name, (start, width, dtype) in self.columns.items():
            values = particles[name][index]
            if name in POSITIONS and shift is not None:
                values = values + shift
            rows[:, start:start + width] = _as_float(values).reshape(len(index), width)
        return rows

    def column(self, rows, name):
        """The values of field ``name`` in ``rows`` (as float64; for positions)."""
        start, width, _ = self.columns[name]
        return np.ascontiguousarray(rows[:, start:start + width])

    def unpack(self, rows, particles, index):
        """Write ``rows`` into the particles ``index`` (arrays already allocated)."""
        for name, (start, width, dtype) in self.columns.items():
            block = np.ascontiguousarray(rows[:, start:start + width])
            target = particles[name]
            values = _from_float(block, dtype)
            target[index] = values.reshape(target[index].shape)


def _as_float(values):
    if values.dtype == np.int64:
        return np.ascontiguousarray(values).view(np.float64)
    return values.astype(np.float64, copy=False)


def _from_float(block, dtype):
    if dtype == np.int64:
        return block.view(np.int64)
    return block.astype(dtype, copy=False)
