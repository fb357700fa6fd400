"""Domain decomposition: a space-filling curve over the global cell grid, cut by cost.

The global grid has the cells of the rank-local cell lists (:mod:`sphmpi.cells`):
the same origin (the domain's lower corner) and edge (``radius / reach``, or a
whole fraction of the period on a periodic axis), so a rank's region is a set
of whole search cells.  Cells are ordered along a Morton (Z-order) curve whose
bits interleave only while an axis still has some, so a thin or elongated
domain wastes no key space on the short axes.  Rank r owns the cells with keys
in ``[cuts[r], cuts[r + 1])``; the cuts split the summed per-cell cost (particle
counts at the start, measured interaction counts later) into equal parts.

For its own cells a rank tabulates which ranks need each cell's particles as
halo and with which periodic shift: those owning a cell within ``reach`` cells
of it.  The table is filled lazily for the cells particles occupy and kept
until the cuts change.

Nothing here knows of MPI or physics; the communicator is only passed through.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from ..cells import cell_edges

__all__ = ["CellSpace", "make_space", "Decomposition", "cut_by_cost",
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
        return self.keys_of(self.coords(x))

    def keys_of(self, coords):
        """Curve keys of global cell coordinates (n, dim)."""
        return _keys(np.ascontiguousarray(coords, dtype=np.int64), self.spread)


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


@nb.njit(cache=True, inline="always")
def _key(c, a0, a1, a2, dim):
    k = a0[c[0]]
    if dim > 1:
        k |= a1[c[1]]
    if dim > 2:
        k |= a2[c[2]]
    return k


@nb.njit(cache=True, inline="always")
def _row_key(coords, i, a0, a1, a2, dim):
    """The key of row i of the (n, dim) cell coordinates."""
    k = a0[coords[i, 0]]
    if dim > 1:
        k |= a1[coords[i, 1]]
    if dim > 2:
        k |= a2[coords[i, 2]]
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
        out[i] = _row_key(coords, i, a0, a1, a2, dim)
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


class Decomposition:
    """Rank ``rank``'s part of a decomposition and its halo table.

    The table lists, for an owned cell, the (dest rank, shift code) pairs its
    particles are sent to; the shift code is ``sum_a (s_a + 1) 3^a`` for a
    shift of s_a periods on axis a.  It is filled lazily, for the cells that
    particles occupy, and kept until the cuts change: per key of this rank's
    range an int32 offset into the entries (-1 until computed) and a count.
    A coarse flag per block of 2^L cells per axis (one contiguous key range of
    the curve) marks blocks whose cells all have their whole search block on
    this rank, unshifted: their particles skip the table (most of a rank's).
    """

    def __init__(self, space, cuts, rank):
        cuts = np.asarray(cuts, dtype=np.int64)
        if cuts[-1] != space.nkeys or np.any(np.diff(cuts) < 0):
            raise ValueError("decomposition cuts must be non-decreasing and end at the key count")
        self.space, self.cuts, self.rank = space, cuts, int(rank)
        span = int(cuts[rank + 1] - cuts[rank])
        self.offset = np.full(span, -1, dtype=np.int32)
        self.count = np.zeros(span, dtype=np.int16)
        self.dest = np.empty(1024, dtype=np.int32)
        self.shift = np.empty(1024, dtype=np.int16)
        self.used = 0
        dim = space.dim
        a = list(space.spread) + [np.zeros(1, dtype=np.int64)] * (3 - dim)
        self._spread = tuple(a)
        self._ncell = np.ones(3, dtype=np.int64)
        self._ncell[:dim] = space.ncell
        self._periodic = np.zeros(3, dtype=np.int64)
        self._periodic[:dim] = space.periodic
        active = [int(math.ceil(math.log2(n))) for n in space.ncell if n > 1]
        self._level = min([3] + active) if active else 0
        self._coarse_shift = self._level * len(active)
        if span:
            first = cuts[rank] >> self._coarse_shift
            last = (cuts[rank + 1] - 1) >> self._coarse_shift
            self.coarse = np.full(last - first + 1, -1, dtype=np.int8)
        else:
            self.coarse = np.zeros(0, dtype=np.int8)

    def owners(self, keys):
        return np.searchsorted(self.cuts, keys, side="right") - 1

    def shift_vectors(self):
        """Shift (in length units) of every shift code, shape (3^dim, dim)."""
        dim = self.space.dim
        codes = np.arange(3 ** dim)
        s = np.stack([(codes // 3 ** a) % 3 - 1 for a in range(dim)], axis=1)
        return s * self.space.length

    def send_list(self, coords):
        """(particle index, dest rank, shift code) of owned particles with cell
        ``coords``, ordered by particle; fills the table where it is missing."""
        a0, a1, a2 = self._spread
        coords = np.ascontiguousarray(coords, dtype=np.int64)
        lo, dim = self.cuts[self.rank], self.space.dim
        keys = self.space.keys_of(coords)
        blocks = (keys >> self._coarse_shift) - (lo >> self._coarse_shift)
        fine = keys - lo
        missing = np.flatnonzero((self.coarse[blocks] < 0) | (
            (self.coarse[blocks] == 0) & (self.offset[fine] < 0)))
        if len(missing):
            self.dest, self.shift, self.used = _fill(
                coords, missing, self.cuts, self.rank, a0, a1, a2, self._ncell, self._periodic,
                self.space.reach, dim, self.offset, self.count, self.dest, self.shift,
                self.used, self.coarse, self._level, self._coarse_shift)
        fine[self.coarse[blocks] == 1] = -1   # interior: no entries
        index, dest, shift = _emit(fine, self.offset, self.count, self.dest, self.shift)
        return index, dest, shift


@nb.njit(cache=True)
def _owner(cuts, key):
    return np.searchsorted(cuts, key, side="right") - 1


@nb.njit(cache=True)
def _cell_entries(c, cuts, rank, a0, a1, a2, ncell, periodic, reach, dim, found_dest,
                  found_shift):
    """The distinct (dest, shift code) of the cell block around cell c; their number."""
    width = 2 * reach + 1
    lo, hi = cuts[rank], cuts[rank + 1]
    u = np.zeros(3, dtype=np.int64)
    nfound = 0
    unshifted = (3 ** dim - 1) // 2
    for b in range(width ** dim):
        code = 0
        power = 1
        ok = True
        rest = b
        for axis in range(dim):
            v = c[axis] + rest % width - reach
            rest //= width
            s = 0
            if v < 0:
                ok = ok and periodic[axis] == 1
                v += ncell[axis]
                s = 1     # the neighbour lies a period below: send shifted up
            elif v >= ncell[axis]:
                ok = ok and periodic[axis] == 1
                v -= ncell[axis]
                s = -1
            u[axis] = v
            code += (s + 1) * power
            power *= 3
        if not ok:
            continue
        k = _key(u, a0, a1, a2, dim)
        if code == unshifted and lo <= k < hi:  # own cell, no shift
            continue
        q = _owner(cuts, k)
        new = True
        for f in range(nfound):
            if found_dest[f] == q and found_shift[f] == code:
                new = False
                break
        if new:
            found_dest[nfound] = q
            found_shift[nfound] = code
            nfound += 1
    return nfound


@nb.njit(cache=True)
def _interior(c, cuts, rank, a0, a1, a2, ncell, periodic, reach, dim, level):
    """1 when every cell of the 2^level block holding cell c sees only cells of this
    rank, unshifted; else 0."""
    lo, hi = cuts[rank], cuts[rank + 1]
    first = np.zeros(3, dtype=np.int64)
    last = np.zeros(3, dtype=np.int64)
    for axis in range(dim):
        if ncell[axis] > 1:
            base = (c[axis] >> level) << level
            first[axis], last[axis] = base - reach, base + (1 << level) - 1 + reach
    u = np.zeros(3, dtype=np.int64)
    for u2 in range(first[2], last[2] + 1):
        for u1 in range(first[1], last[1] + 1):
            for u0 in range(first[0], last[0] + 1):
                u[0], u[1], u[2] = u0, u1, u2
                inside = True
                for axis in range(dim):
                    if u[axis] < 0 or u[axis] >= ncell[axis]:
                        if periodic[axis] == 1:
                            return 0        # an image: not interior
                        inside = False
                if inside:
                    k = _key(u, a0, a1, a2, dim)
                    if k < lo or k >= hi:
                        return 0
    return 1


@nb.njit(cache=True)
def _fill(coords, missing, cuts, rank, a0, a1, a2, ncell, periodic, reach, dim, offset, count,
          dest, shift, used, coarse, level, coarse_shift):
    """Flag the blocks and add the table entries of the cells of ``missing``."""
    lo = cuts[rank]
    coarse_lo = lo >> coarse_shift
    nblock = (2 * reach + 1) ** dim
    found_dest = np.empty(nblock, dtype=np.int64)
    found_shift = np.empty(nblock, dtype=np.int64)
    c = np.zeros(3, dtype=np.int64)
    for t in range(missing.shape[0]):
        i = missing[t]
        for axis in range(dim):
            c[axis] = coords[i, axis]
        key = _key(c, a0, a1, a2, dim)
        b = (key >> coarse_shift) - coarse_lo
        if coarse[b] < 0:
            coarse[b] = _interior(c, cuts, rank, a0, a1, a2, ncell, periodic, reach, dim, level)
        if coarse[b] == 1 or offset[key - lo] >= 0:
            continue
        nfound = _cell_entries(c, cuts, rank, a0, a1, a2, ncell, periodic, reach, dim,
                               found_dest, found_shift)
        if used + nfound > dest.shape[0]:
            grown_d = np.empty(2 * dest.shape[0] + nfound, dtype=dest.dtype)
            grown_s = np.empty(2 * dest.shape[0] + nfound, dtype=shift.dtype)
            grown_d[:used] = dest[:used]
            grown_s[:used] = shift[:used]
            dest, shift = grown_d, grown_s
        for f in range(nfound):
            dest[used + f] = found_dest[f]
            shift[used + f] = found_shift[f]
        offset[key - lo] = used
        count[key - lo] = nfound
        used += nfound
    return dest, shift, used


@nb.njit(cache=True)
def _emit(fine, offset, count, dest, shift):
    """(particle, dest, shift) for every table entry of every particle, by particle."""
    total = 0
    for i in range(fine.shape[0]):
        if fine[i] >= 0:
            total += count[fine[i]]
    index = np.empty(total, dtype=np.int64)
    out_dest = np.empty(total, dtype=np.int64)
    out_shift = np.empty(total, dtype=np.int64)
    m = 0
    for i in range(fine.shape[0]):
        k = fine[i]
        if k < 0:
            continue
        for e in range(offset[k], offset[k] + count[k]):
            index[m], out_dest[m], out_shift[m] = i, dest[e], shift[e]
            m += 1
    return index, out_dest, out_shift
