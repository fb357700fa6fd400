"""Run under mpiexec: migration and halo of random particles against brute force.

Usage: check_distribution.py CASE.  Every rank builds the same particles,
keeps its share, then for a few rounds moves them, migrates, (once) rebalances
and builds the halo.  Checked each round, against quantities computed here
from scratch on the gathered particles:

* migration keeps the set of ids and every particle's mass exactly;
* the halo is exactly the particles (and periodic images) whose cells lie
  within ``reach`` cells of a cell this rank owns;
* it holds every particle or image within the search radius of an owned one.

Prints ``ok <rank> <owned> <halo>`` per rank; any failure raises, which aborts
the job.
"""
import itertools
import os
import sys

import numpy as np

from sphmpi.fields import ParticleSet
from sphmpi.parallel.comm import install_abort_on_error, world
from sphmpi.parallel.distribution import Distribution

CASES = {  # name: (n, lower, upper, periodic axes, radius, cluster)
    "box2d": (3000, (0.0, 0.0), (1.0, 0.7), (), 0.06, False),
    "periodic2d": (2500, (0.0, 0.0), (1.0, 1.0), (0, 1), 0.07, False),
    "mixed3d": (3000, (0.0, 0.0, 0.0), (1.0, 0.6, 0.5), (0,), 0.12, False),
    "thin2d": (1500, (0.0, 0.0), (4.0, 0.05), (0,), 0.05, False),
    "crowded2d": (800, (0.0, 0.0), (1.0, 1.0), (), 0.05, True),
}
FIELDS = ("id", "kind", "x", "m")


def initial(case):
    n, lower, upper, periodic, radius, cluster = CASES[case]
    rng = np.random.default_rng(42)
    lo, hi = np.array(lower), np.array(upper)
    x = lo + rng.random((n, len(lower))) * (hi - lo)
    if cluster:  # all but a few in one corner, inside one cell
        x[5:] = lo + 0.3 * radius + rng.random((n - 5, len(lower))) * 0.1 * radius
    p = ParticleSet(FIELDS, n, len(lower))
    p["x"][...] = x
    p["id"][...] = np.arange(n)
    p["m"][...] = rng.random(n)
    return p, lo, hi, periodic, radius


def move(p, owned, lo, hi, periodic, radius, step):
    """A displacement of up to 0.3 radius fixed by id and round (any rank count agrees)."""
    ids = p["id"][owned]
    phase = ids[:, None] * 0.7071 + step * 1.3 + np.arange(p.dim)[None, :]
    p["x"][owned] += 0.3 * radius * np.sin(phase)
    x = p["x"]
    for a in range(p.dim):
        if a in periodic:
            x[owned, a] = lo[a] + np.mod(x[owned, a] - lo[a], hi[a] - lo[a])
        else:
            x[owned, a] = np.clip(x[owned, a], lo[a], hi[a])


def expected_halo(dist, everyone_x, everyone_id):
    """(id, shift) pairs of the images in cells within reach of this rank's cells."""
    space, d = dist.space, dist.decomposition
    dim = space.dim
    grids = np.meshgrid(*[np.arange(n) for n in space.ncell], indexing="ij")
    cells = np.stack([g.ravel() for g in grids], axis=1).astype(np.int64)
    mine = cells[(d.owners(space.keys_of(cells)) == dist.comm.rank)]
    near = np.zeros([n + 2 * space.reach for n in space.ncell], dtype=bool)  # padded
    for offset in itertools.product(range(-space.reach, space.reach + 1), repeat=dim):
        near[tuple((mine + space.reach + np.array(offset)).T)] = True
    owner = d.owners(space.keys(everyone_x))
    coords = space.coords(everyone_x)
    out = set()
    for shift in itertools.product(*[(-1, 0, 1) if a in space.periodic.nonzero()[0] else (0,)
                                     for a in range(dim)]):
        s = np.array(shift)
        c = coords + s * space.ncell + space.reach
        inside = np.all((c >= 0) & (c < np.array(near.shape)), axis=1)
        hit = np.zeros(len(c), dtype=bool)
        hit[inside] = near[tuple(c[inside].T)]
        if not s.any():
            hit &= owner != dist.comm.rank
        out |= {(int(i), shift) for i in everyone_id[hit]}
    return out


def main():
    case = sys.argv[1]
    comm = world()
    install_abort_on_error(comm)
    p, lo, hi, periodic, radius = initial(case)
    mass = p["m"].copy()
    n = p.n
    dist = Distribution.start(comm, p, lower=lo, upper=hi, periodic=periodic, radius=radius,
                              reach=2)
    length = dist.space.length
    for step in range(4):
        owned = dist.owned_index(p)
        move(p, owned, lo, hi, periodic, radius, step)
        if step == 2:  # cut by a made-up cost: many particles change owner at once
            dist.rebalance(p, (p["id"] % 7 + 1).astype(np.int64))
        halo = dist.prepare(p, FIELDS)
        k = halo.n_owned
        everyone = comm.allgatherv(np.column_stack([p["id"][:k].astype(np.float64),
                                                    p["m"][:k], p["x"][:k]]))
        ids = everyone[:, 0].astype(np.int64)
        order = np.argsort(ids)
        assert np.array_equal(ids[order], np.arange(n)), "migration lost or duplicated ids"
        assert np.array_equal(everyone[order, 1], mass), "migration changed a mass"
        x_all = everyone[order, 2:]
        # The halo received, as (id, shift in periods).
        hid, hx = p["id"][k:], p["x"][k:]
        shifts = np.zeros((len(hid), p.dim), dtype=np.int64)
        for a in range(p.dim):
            if length[a] > 0:
                shifts[:, a] = np.rint((hx[:, a] - x_all[hid, a]) / length[a])
        assert np.array_equal(hx, x_all[hid] + shifts * length), "an image is misplaced"
        got = {(int(i), tuple(int(v) for v in s)) for i, s in zip(hid, shifts)}
        assert len(got) == len(hid), "a particle arrived twice with the same shift"
        want = expected_halo(dist, x_all, np.arange(n))
        assert got == want, (f"rank {comm.rank}: halo differs from the cell query: "
                             f"{len(got - want)} extra, {len(want - got)} missing")
        # Everything within the radius of an owned particle is there.
        present = {(int(i), (0,) * p.dim) for i in p["id"][:k]} | got
        for shift in itertools.product(*[(-1, 0, 1) if length[a] > 0 else (0,)
                                         for a in range(p.dim)]):
            y = x_all + np.array(shift) * length
            d2 = ((p["x"][:k, None, :] - y[None, :, :]) ** 2).sum(axis=2)
            close = np.flatnonzero((d2 < radius ** 2).any(axis=0))
            missing = [j for j in close if (int(j), shift) not in present]
            assert not missing, f"rank {comm.rank}: {len(missing)} neighbours not in the halo"
    os.write(1, f"ok {comm.rank} {halo.n_owned} {halo.n_halo}\n".encode())


if __name__ == "__main__":
    main()
