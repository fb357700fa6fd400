"""Cell list against brute force: identical neighbour sets, canonical order."""
import itertools

import numpy as np
import pytest

from sphmpi.cells import build_cells, make_grid, neighbour_pairs


def brute_force_pairs(x, radius, lower, upper, periodic):
    """All (i, j) with |x_i - x_j| < radius, minimum image on periodic axes.

    The image is formed as x_i - (x_j + shift), the cell list's own arithmetic, so
    that pairs at exactly the radius round the same way in both.
    """
    xi, xj = x[:, None, :], x[None, :, :]
    shift = np.zeros(np.broadcast_shapes(xi.shape, xj.shape))
    for axis in periodic:
        period = upper[axis] - lower[axis]
        shift[..., axis] = period * np.round((xi[..., axis] - xj[..., axis]) / period)
    d = xi - (xj + shift)
    close = np.sum(d * d, axis=-1) < radius * radius
    return set(zip(*np.nonzero(close)))


def cloud(kind, dim, n, rng):
    lower, upper = np.zeros(dim), np.ones(dim)
    if kind == "random":
        x = rng.uniform(0.0, 1.0, (n, dim))
    elif kind == "clustered":
        centres = rng.uniform(0.2, 0.8, (4, dim))
        x = np.clip(centres[rng.integers(0, 4, n)] + rng.normal(0.0, 0.03, (n, dim)), 0.0,
                    np.nextafter(1.0, 0.0))
    elif kind == "lattice":
        k = int(round(n ** (1.0 / dim)))
        g = np.arange(k) / k
        x = np.array(list(itertools.product(g, repeat=dim)))
    elif kind == "one_cell":
        x = 0.5 + rng.uniform(0.0, 0.01, (n, dim))
    else:
        raise ValueError(kind)
    return x, lower, upper


KINDS = ["random", "clustered", "lattice", "one_cell"]


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("reach", [1, 2, 3])
def test_matches_brute_force(dim, kind, reach):
    rng = np.random.default_rng(dim * 100 + reach)
    n = {1: 300, 2: 400, 3: 500}[dim]
    x, lower, upper = cloud(kind, dim, n, rng)
    radius = {1: 0.03, 2: 0.11, 3: 0.21}[dim]
    for periodic in [()] + [tuple(p) for p in itertools.combinations(range(dim), 1)] + \
            [tuple(range(dim))]:
        grid = make_grid(x, radius, lower, upper, periodic, reach)
        cells = build_cells(x, grid)
        found = neighbour_pairs(cells, x, radius)
        assert len(found) == len(set(map(tuple, found))), "a pair was visited twice"
        assert set(map(tuple, found)) == brute_force_pairs(x, radius, lower, upper, periodic)


def test_particles_on_cell_faces_and_domain_edges():
    """A lattice whose spacing equals the cell edge puts every particle on a face."""
    radius, reach = 0.2, 2
    g = np.arange(0, 10) * 0.1  # cell edge radius / reach = 0.1
    x = np.array(list(itertools.product(g, g)))
    lower, upper = np.zeros(2), np.ones(2)
    for periodic in [(), (0,), (1,), (0, 1)]:
        cells = build_cells(x, make_grid(x, radius, lower, upper, periodic, reach))
        found = set(map(tuple, neighbour_pairs(cells, x, radius)))
        assert found == brute_force_pairs(x, radius, lower, upper, periodic)


def test_periodic_corners_see_each_other():
    eps = 1e-3
    x = np.array(list(itertools.product([eps, 1.0 - eps], repeat=3)))
    lower, upper = np.zeros(3), np.ones(3)
    cells = build_cells(x, make_grid(x, 0.05, lower, upper, (0, 1, 2), 1))
    found = set(map(tuple, neighbour_pairs(cells, x, 0.05)))
    assert found == {(i, j) for i in range(8) for j in range(8)}
    cells = build_cells(x, make_grid(x, 0.05, lower, upper, (), 1))
    assert set(map(tuple, neighbour_pairs(cells, x, 0.05))) == {(i, i) for i in range(8)}


def test_query_points_match_brute_force():
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 1, (600, 2))
    pts = rng.uniform(-0.2, 1.2, (300, 2))  # some far outside the particles' grid
    radius = 0.08
    cells = build_cells(x, make_grid(x, radius, np.zeros(2), np.ones(2), (), 2))
    found = set(map(tuple, neighbour_pairs(cells, x, radius, targets=pts)))
    d = pts[:, None, :] - x[None, :, :]
    expected = set(zip(*np.nonzero(np.sum(d * d, axis=-1) < radius ** 2)))
    assert found == expected


def test_canonical_order_is_independent_of_input_order():
    """Each particle sees its neighbours' ids in the same sequence for any input order."""
    rng = np.random.default_rng(7)
    x = rng.uniform(0, 1, (500, 2))
    ids = np.arange(500)
    perm = rng.permutation(500)
    lower, upper = np.zeros(2), np.ones(2)

    def sequences(x, ids):
        cells = build_cells(x, make_grid(x, 0.1, lower, upper, (0,), 2), ids)
        out = {}
        for i, j in neighbour_pairs(cells, x, 0.1):
            out.setdefault(ids[i], []).append(ids[j])
        return out

    assert sequences(x, ids) == sequences(x[perm], ids[perm])


@pytest.mark.parametrize("crowded", [False, True])
def test_particles_sorted_by_cell_then_id(crowded):
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 1, (400, 2))
    if crowded:  # most particles in one cell: the full-sort branch
        x[:300] = 0.55 + 0.01 * rng.uniform(0, 1, (300, 2))
    ids = rng.permutation(400) * 3 + 11
    grid = make_grid(x, 0.1, np.zeros(2), np.ones(2), (), 1)
    cells = build_cells(x, grid, ids)
    for c in range(len(cells.cell_start) - 1):
        members = cells.order[cells.cell_start[c]:cells.cell_start[c + 1]]
        assert np.all(np.diff(ids[members]) > 0)
    assert sorted(cells.order) == list(range(400))


def test_grid_is_anchored_at_the_global_origin():
    """Two subsets of one cloud put shared particles into the same global cells."""
    rng = np.random.default_rng(4)
    x = rng.uniform(0, 1, (300, 2))
    lower = np.array([-0.37, -0.11])
    a = make_grid(x, 0.1, lower, None, (), 2)
    b = make_grid(x[x[:, 0] > 0.6], 0.1, lower, None, (), 2)
    assert np.array_equal(a.edge, b.edge) and np.array_equal(a.origin, b.origin)
    for p in x[x[:, 0] > 0.6]:
        ga = np.floor((p - a.origin[:2]) / a.edge[:2])
        gb = np.floor((p - b.origin[:2]) / b.edge[:2])
        assert np.array_equal(ga, gb)


@pytest.mark.parametrize("bad, message", [
    (np.nan, "particle 3 has a non-finite position"),
    (1.0, "particle 3 lies outside the period"),
])
def test_bad_positions_are_named(bad, message):
    x = np.full((5, 2), 0.5)
    x[3, 0] = bad
    with pytest.raises(ValueError, match=message):
        make_grid(x, 0.1, np.zeros(2), np.ones(2), (0,), 1)


def test_period_too_short_is_an_error():
    x = np.full((2, 2), 0.5)
    with pytest.raises(ValueError, match="periodic axis 1: period 1 is shorter"):
        make_grid(x, 0.45, np.zeros(2), np.ones(2), (1,), 1)
