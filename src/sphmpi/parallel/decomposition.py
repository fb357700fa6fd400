"""Domain decomposition: a space-filling curve over the global cell grid, cut by cost.

The global grid has the cells of the rank-local cell lists (:mod:`sphmpi.cells`):
the same origin (the domain's lower corner) and edge (``radius / reach``, or a
whole fraction of the period on a periodic axis), so a rank's region is a set
of whole search cells.  Cells are ordered along a Morton (Z-order) curve whose
bits interleave only while an axis still has some, so a thin or elongated
domain wastes no key space on the short axes.  Rank r owns the cells with keys
in ``[cuts[r], cuts[r + 1])``; the cuts split the summed per-cell cost (particle
counts at the start, measured interaction counts later) into equal parts.

For its own cells a rank tabulates, once per decomposition, which ranks need
each cell's particles as halo and with which periodic shift: the cells within
``reach`` cells of any cell of theirs.  The relation is symmetric, so the ranks
a rank sends to are the ranks it receives from (its *peers*).

Nothing here knows of MPI or physics; the communicator is only passed through.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..cells import cell_edges

__all__ = ["CellSpace", "make_space", "Decomposition", "decompose", "cut_by_cost",
           "cell_costs"]

MARGIN = 2  # cells added beyond the particles on non-periodic axes


@dataclass(frozen=True)
class CellSpace:
    """The global cell grid and its curve.

    origin, edge : per axis, as in :class:`sphmpi.cells.Grid`.
    first : global cell index (floor((x - origin) / edge)) of cell 0 per axis.
    ncell : cells per axis.
    periodic : 1 on periodic axes.
    reach : search reach in cells.
    spread : per axis, the Morton bits of each cell coordinate (ncell[a] values).
    nkeys : one past the largest key.
    """

    origin: np.ndarray
    edge: np.ndarray
    first: np.ndarray
    ncell: np.ndarray
    periodic: np.ndarray
    reach: int
    spread: tuple
    nkeys: int

    @property
    def dim(self):
        return len(self.origin)

    @property
    def length(self):
        """Period per axis (0 on non-periodic axes)."""
        return np.where(self.periodic == 1, self.edge * self.ncell, 0.0)

    def coords(self, x):
        """Global cell coordinates (n, dim) of positions x, clamped into the grid."""
        return _coords(np.ascontiguousarray(x, dtype=np.float64), self.origin, self.edge,
                       self.first, self.ncell)

    def keys(self, x):
        """Curve keys of positions x."""
        return _keys(self.coords(x), self.spread)


def _spread_tables(ncell):
    """Per axis, coordinate -> its bits placed in the interleaved key."""
    bits = [max(1, int(math.ceil(math.log2(n)))) if n > 1 else 0 for n in ncell]
    position = [[] for _ in ncell]
    k = 0
    for b in range(max(bits, default=0)):
        for a in range(len(ncell)):
            if b < bits[a]:
                position[a].append(k)
                k += 1
    if k > 62:
        raise ValueError(f"the cell grid {list(map(int, ncell))} needs {k} key bits; at most "
                         "62 are available (reduce the domain or enlarge h)")
    tables = []
    for a, n in enumerate(ncell):
        c = np.arange(n, dtype=np.int64)
        t = np.zeros(n, dtype=np.int64)
        for b, pos in enumerate(position[a]):
            t |= ((c >> b) & 1) << pos
        tables.append(t)
    return tuple(tables), 1 << k


def make_space(lower, upper, periodic, radius, reach, x):
    """The global cell grid of a domain, covering also the particles ``x`` outside it."""
    dim = len(lower)
    edge = np.array(cell_edges(radius, lower, upper, periodic, reach, dim))
    origin = np.array(lower, dtype=np.float64)
    first = np.zeros(dim, dtype=np.int64)
    ncell = np.zeros(dim, dtype=np.int64)
    flags = np.zeros(dim, dtype=np.int64)
    x = np.asarray(x, dtype=np.float64)
    for a in range(dim):
        if a in periodic:
            ncell[a], flags[a] = int(round((upper[a] - lower[a]) / edge[a])), 1
            continue
        lo = min(float(lower[a]), float(x[:, a].min()) if len(x) else lower[a])
        hi = max(float(upper[a]), float(x[:, a].max()) if len(x) else upper[a])
        first[a] = int(math.floor((lo - origin[a]) / edge[a])) - MARGIN
        ncell[a] = int(math.floor((hi - origin[a]) / edge[a])) + MARGIN - first[a] + 1
    spread, nkeys = _spread_tables(ncell)
    return CellSpace(origin, edge, first, ncell, flags, int(reach), spread, nkeys)


@nb.njit(cache=True)
def _coords(x, origin, edge, first, ncell):
    n, dim = x.shape
    out = np.empty((n, dim), dtype=np.int64)
    for i in range(n):
        for a in range(dim):
            c = math.floor((x[i, a] - origin[a]) / edge[a]) - first[a]
            out[i, a] = int(min(max(c, 0.0), ncell[a] - 1.0))
    return out


@nb.njit(cache=True)
def _key(c, a0, a1, a2, dim):
    k = a0[c[0]]
    if dim > 1:
        k |= a1[c[1]]
    if dim > 2:
        k |= a2[c[2]]
    return k


def _keys(coords, spread):
    dim = coords.shape[1]
    a = list(spread) + [np.zeros(1, dtype=np.int64)] * (3 - dim)
    return _keys_of(coords, a[0], a[1], a[2])


@nb.njit(cache=True)
def _keys_of(coords, a0, a1, a2):
    n, dim = coords.shape
    out = np.empty(n, dtype=np.int64)
    for i in range(n):
        out[i] = _key(coords[i], a0, a1, a2, dim)
    return out


def cut_by_cost(keys, costs, size, nkeys):
    """Cuts (size + 1 keys) splitting the summed ``costs`` of cells ``keys`` evenly.

    ``keys`` need not be sorted or unique (costs of equal keys add up).  Integer
    costs make the cuts exact and the same on every rank.
    """
    keys = np.asarray(keys, dtype=np.int64)
    costs = np.asarray(costs, dtype=np.int64)
    order = np.argsort(keys, kind="stable")
    keys, costs = keys[order], costs[order]
    unique, start = np.unique(keys, return_index=True)
    per_cell = np.add.reduceat(costs, start) if len(keys) else costs
    cumulative = np.cumsum(per_cell)
    total = int(cumulative[-1]) if len(cumulative) else 0
    cuts = np.empty(size + 1, dtype=np.int64)
    cuts[0], cuts[size] = 0, nkeys
    for r in range(1, size):
        i = int(np.searchsorted(cumulative, (total * r) // size, side="right"))
        cuts[r] = unique[i] if i < len(unique) else nkeys
    return np.maximum.accumulate(cuts)


def cell_costs(space, x, weights):
    """(keys, summed weights) of the occupied cells of positions x."""
    keys = space.keys(x)
    unique, inverse = np.unique(keys, return_inverse=True)
    return unique, np.bincount(inverse, weights=weights, minlength=len(unique)).astype(np.int64)


@dataclass(frozen=True)
class Decomposition:
    """Rank ``rank``'s part of a decomposition and its halo table.

    For the owned cell of key k, entries ``table_start[k - cuts[rank]]`` to the
    next start list the (dest rank, shift code) pairs its particles are sent
    to; the shift code is ``sum_a (s_a + 1) 3^a`` for a shift of s_a periods
    on axis a.
    """

    space: CellSpace
    cuts: np.ndarray
    rank: int
    table_start: np.ndarray
    table_dest: np.ndarray
    table_shift: np.ndarray
    peers: np.ndarray

    def owners(self, keys):
        return np.searchsorted(self.cuts, keys, side="right") - 1

    def shift_vectors(self):
        """Shift (in length units) of every shift code, shape (3^dim, dim)."""
        dim = self.space.dim
        codes = np.arange(3 ** dim)
        s = np.stack([(codes // 3 ** a) % 3 - 1 for a in range(dim)], axis=1)
        return s * self.space.length


def decompose(space, cuts, rank):
    """The :class:`Decomposition` of ``rank`` for ``cuts``."""
    if cuts[-1] != space.nkeys or np.any(np.diff(cuts) < 0):
        raise ValueError("decomposition cuts must be non-decreasing and end at the key count")
    dim = space.dim
    a = list(space.spread) + [np.zeros(1, dtype=np.int64)] * (3 - dim)
    ncell3 = np.ones(3, dtype=np.int64)
    ncell3[:dim] = space.ncell
    periodic3 = np.zeros(3, dtype=np.int64)
    periodic3[:dim] = space.periodic
    start, dest, shift = _table(cuts, rank, a[0], a[1], a[2], ncell3, periodic3, space.reach, dim)
    peers = np.unique(dest)
    return Decomposition(space, np.asarray(cuts, dtype=np.int64), int(rank), start, dest,
                         shift, peers)


@nb.njit(cache=True)
def _owner(cuts, key):
    return np.searchsorted(cuts, key, side="right") - 1


@nb.njit(cache=True)
def _table(cuts, rank, a0, a1, a2, ncell, periodic, reach, dim):
    lo, hi = cuts[rank], cuts[rank + 1]
    count = hi - lo
    # The owned cells: every cell of the grid whose key falls in [lo, hi).
    cell_of = np.full(count, -1, dtype=np.int64)
    coords = np.empty((count, 3), dtype=np.int64)
    c = np.zeros(3, dtype=np.int64)
    for c2 in range(ncell[2]):
        for c1 in range(ncell[1]):
            for c0 in range(ncell[0]):
                c[0], c[1], c[2] = c0, c1, c2
                k = _key(c, a0, a1, a2, dim)
                if lo <= k < hi:
                    cell_of[k - lo] = 1
                    coords[k - lo, 0], coords[k - lo, 1], coords[k - lo, 2] = c0, c1, c2
    width = 2 * reach + 1
    nblock = width ** dim
    start = np.zeros(count + 1, dtype=np.int64)
    dest = np.empty(16, dtype=np.int64)
    shift = np.empty(16, dtype=np.int64)
    found_dest = np.empty(nblock, dtype=np.int64)
    found_shift = np.empty(nblock, dtype=np.int64)
    n = 0
    u = np.zeros(3, dtype=np.int64)
    for k in range(count):
        start[k] = n
        if cell_of[k] < 0:
            continue
        nfound = 0
        for b in range(nblock):
            code = 0
            power = 1
            ok = True
            rest = b
            for axis in range(dim):
                o = rest % width - reach
                rest //= width
                v = coords[k, axis] + o
                s = 0
                if v < 0:
                    if periodic[axis] == 0:
                        ok = False
                    v += ncell[axis]
                    s = 1     # the neighbour lies a period below: send shifted up
                elif v >= ncell[axis]:
                    if periodic[axis] == 0:
                        ok = False
                    v -= ncell[axis]
                    s = -1
                u[axis] = v
                code += (s + 1) * power
                power *= 3
            if not ok:
                continue
            q = _owner(cuts, _key(u, a0, a1, a2, dim))
            if q == rank and code == (power - 1) // 2:  # own cell, no shift
                continue
            new = True
            for f in range(nfound):
                if found_dest[f] == q and found_shift[f] == code:
                    new = False
                    break
            if new:
                found_dest[nfound] = q
                found_shift[nfound] = code
                nfound += 1
        for f in range(nfound):
            if n == dest.shape[0]:
                grown = np.empty(2 * n, dtype=np.int64)
                grown[:n] = dest
                dest = grown
                grown = np.empty(2 * n, dtype=np.int64)
                grown[:n] = shift
                shift = grown
            dest[n] = found_dest[f]
            shift[n] = found_shift[f]
            n += 1
    start[count] = n
    return start, dest[:n].copy(), shift[:n].copy()
