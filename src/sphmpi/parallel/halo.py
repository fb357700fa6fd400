"""Halo exchange: copies of the peers' particles near this rank's cells, and images.

Send lists come from the decomposition's table: a particle of owned cell c goes
to every (peer, shift) the table lists for c, its position shifted by whole
periods for a periodic image.  Images of a rank's own particles (a periodic run
on one rank, or a rank touching the period's two ends) take the same path as a
message to itself.  After the cell sort the lists are remapped to the sorted
positions, so later refreshes pack and unpack by index without searching.

Only the fields asked for are sent: at the build the positions, ids, kinds and
the first stage's inputs, later only the fields a stage needs and an earlier
one changed (see :class:`sphmpi.solver.Solver`).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .pack import Packing

__all__ = ["Halo", "send_list"]


@nb.njit(cache=True)
def _send_list(keys, lo, table_start, table_dest, table_shift):
    n = 0
    for i in range(keys.shape[0]):
        k = keys[i] - lo
        n += table_start[k + 1] - table_start[k]
    index = np.empty(n, dtype=np.int64)
    dest = np.empty(n, dtype=np.int64)
    shift = np.empty(n, dtype=np.int64)
    m = 0
    for i in range(keys.shape[0]):
        k = keys[i] - lo
        for e in range(table_start[k], table_start[k + 1]):
            index[m], dest[m], shift[m] = i, table_dest[e], table_shift[e]
            m += 1
    return index, dest, shift


def send_list(decomposition, keys):
    """(particle index, dest rank, shift code) of the owned particles with ``keys``,
    ordered by destination, then by particle index."""
    d = decomposition
    index, dest, shift = _send_list(keys, d.cuts[d.rank], d.table_start, d.table_dest,
                                    d.table_shift)
    order = np.argsort(dest, kind="stable")
    return index[order], dest[order], shift[order]


class Halo:
    """The halo of one cell-list build: who gets which particle, where halos sit."""

    def __init__(self, comm, decomposition, keys):
        """The send lists of the owned particles with cell ``keys`` (their stored
        positions 0..n-1), and the receive counts agreed with the peers."""
        self.comm = comm
        self.decomposition = decomposition
        index, dest, shift = send_list(decomposition, keys)
        self.peers = [int(q) for q in decomposition.peers]
        self.send_counts = np.array([np.count_nonzero(dest == q) for q in self.peers],
                                    dtype=np.int64)
        self.bounds = np.concatenate(([0], np.cumsum(self.send_counts)))
        self.recv_counts = comm.exchange_counts(self.peers, self.send_counts)
        self.send_index, self.send_shift = index, shift
        self.n_owned = len(keys)
        self.recv_index = np.arange(self.n_owned, self.n_owned + int(self.recv_counts.sum()))
        self._packings = {}

    @property
    def n_halo(self):
        return len(self.recv_index)

    def fill(self, particles, fields):
        """Send ``fields`` (``x`` among them, shifted for images) and store what arrives
        in the halo slots after the owned particles."""
        shift = self.decomposition.shift_vectors()[self.send_shift]
        self._send(particles, fields, shift)

    def _send(self, particles, fields, shift=None):
        key = tuple(fields)
        packing = self._packings.get(key)
        if packing is None:
            packing = self._packings[key] = Packing(particles, fields)
        rows = packing.pack(particles, self.send_index, shift=shift)
        b = self.bounds
        received = self.comm.exchange(self.peers, [rows[b[k]:b[k + 1]]
                                                   for k in range(len(self.peers))],
                                      self.recv_counts)
        if self.n_halo:
            packing.unpack(np.concatenate(received), particles, self.recv_index)

    def reorder(self, order):
        """The particles were permuted by ``order`` (new k holds old order[k])."""
        where = np.empty_like(order)
        where[order] = np.arange(len(order))
        self.send_index = where[self.send_index]
        self.recv_index = where[self.recv_index]

    def refresh(self, particles, fields):
        """Send the current ``fields`` of the owned particles again (never ``x``: it
        does not change while one cell list stands)."""
        if "x" in fields:
            raise ValueError("positions are sent when the halo is built, never refreshed")
        if fields:
            self._send(particles, fields)
