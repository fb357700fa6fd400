"""Particle set generators: fluid lattices, wall shells, particle files."""
import math

import numpy as np
import pytest

from sphmpi.geometry import box_mask, fill_box, load_particles, wall_layers
from sphmpi.io import write_snapshot


def lattice_keys(x, lower, dx):
    """Integer lattice index of every point; fails unless each lies on ``lower + (i + 0.5) dx``."""
    offsets = (np.asarray(x) - np.asarray(lower)) / dx - 0.5
    keys = np.round(offsets).astype(np.int64)
    np.testing.assert_allclose(offsets, keys, rtol=0.0, atol=1e-9)
    return keys


def key_set(keys):
    return {tuple(row) for row in keys.tolist()}


BOXES = {
    1: ([0.5], [2.0], 0.25),
    2: ([-1.0, 0.0], [1.0, 0.6], 0.1),
    3: ([0.0, 0.0, 0.0], [0.3, 0.2, 0.5], 0.05),
}


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_fill_box_counts_spacing_and_volume(dim):
    lower, upper, dx = BOXES[dim]
    x = fill_box(lower, upper, dx)
    cells = [round((hi - lo) / dx) for lo, hi in zip(lower, upper)]
    assert x.shape == (math.prod(cells), dim)
    assert box_mask(x, lower, upper).all()
    keys = lattice_keys(x, lower, dx)
    assert len(key_set(keys)) == len(x)
    assert (keys.min(axis=0) == 0).all() and (keys.max(axis=0) == np.array(cells) - 1).all()
    volume = math.prod(hi - lo for lo, hi in zip(lower, upper))
    assert len(x) * dx**dim == pytest.approx(volume, rel=1e-12)


def test_fill_box_orders_axis_zero_fastest():
    x = fill_box([0.0, 0.0], [0.3, 0.2], 0.1)
    np.testing.assert_allclose(x[:4], [[0.05, 0.05], [0.15, 0.05], [0.25, 0.05], [0.05, 0.15]])


def test_fill_box_rejects_extent_that_is_not_whole_number_of_dx():
    with pytest.raises(ValueError, match=r"axis 1 \(y\) extent 0\.95 .*dx=0\.1"):
        fill_box([0.0, 0.0], [1.0, 0.95], 0.1)
    # Round-off of the ratio (0.3 / 0.1 = 2.9999999999999996) is not an error.
    assert len(fill_box([0.0], [0.3], 0.1)) == 3


@pytest.mark.parametrize("lower, upper, dx", [
    ([0.0, 0.0], [1.0, 0.0], 0.1),
    ([0.0, 0.0], [1.0], 0.1),
    ([0.0] * 4, [1.0] * 4, 0.1),
    ([0.0], [1.0], 0.0),
    ([0.0], [np.inf], 0.1),
])
def test_fill_box_rejects_bad_box(lower, upper, dx):
    with pytest.raises(ValueError):
        fill_box(lower, upper, dx)


def test_open_tank_walls_continue_the_fluid_lattice():
    lower, upper, dx, layers = [0.0, 0.0], [1.0, 0.6], 0.1, 3
    nx, ny = 10, 6
    fluid = fill_box(lower, upper, dx)
    wall = wall_layers(lower, upper, dx, layers=layers, sides=["-x", "+x", "-y"])

    assert len(wall) == (nx + 2 * layers) * (ny + layers) - nx * ny
    assert not box_mask(wall, lower, upper).any()
    both = np.concatenate([fluid, wall])
    keys = lattice_keys(both, lower, dx)  # every point on the fluid's lattice
    assert len(key_set(keys)) == len(both)  # so distinct points are at least dx apart
    # Together they fill the box grown on the walled sides: no gap, corners filled,
    # nothing above the open top.
    grown = fill_box([-layers * dx, -layers * dx], [1.0 + layers * dx, 0.6], dx)
    assert key_set(keys) == key_set(lattice_keys(grown, lower, dx))
    assert wall[:, 1].max() < upper[1]
    assert wall[:, 1].min() == pytest.approx(-(layers - 0.5) * dx)


def test_closed_cube_shell_count_and_fill():
    lower, upper, dx, layers = [0.0, 0.0, 0.0], [0.4, 0.3, 0.2], 0.1, 2
    wall = wall_layers(lower, upper, dx, layers=layers,
                       sides=("-x", "+x", "-y", "+y", "-z", "+z"))
    assert len(wall) == (4 + 4) * (3 + 4) * (2 + 4) - 4 * 3 * 2
    assert not box_mask(wall, lower, upper).any()
    keys = lattice_keys(np.concatenate([fill_box(lower, upper, dx), wall]), lower, dx)
    grown = fill_box(np.subtract(lower, 0.2), np.add(upper, 0.2), dx)
    assert key_set(keys) == key_set(lattice_keys(grown, lower, dx))
    assert len(key_set(keys)) == len(keys)


def test_wall_order_is_lattice_order_axis_zero_fastest():
    wall = wall_layers([0.0, 0.0], [0.3, 0.2], 0.1, layers=1, sides=["-y", "+x"])
    keys = lattice_keys(wall, [0.0, 0.0], 0.1)
    order = np.lexsort(keys.T)
    assert (order == np.arange(len(keys))).all()


def test_one_dimensional_walls():
    wall = wall_layers([0.0], [1.0], 0.25, layers=2, sides=["-x", "+x"])
    np.testing.assert_allclose(wall[:, 0], [-0.375, -0.125, 1.125, 1.375])


def test_extend_raises_open_tank_walls_above_the_box():
    lower, upper, dx, layers = [0.0, 0.0], [0.4, 0.3], 0.1, 2
    wall = wall_layers(lower, upper, dx, layers=layers, sides=["-x", "+x", "-y"],
                       extend={"+y": 0.5})
    assert len(wall) == (4 + 2 * layers) * (3 + 5 + layers) - 4 * (3 + 5)
    # The hollow inside reaches 0.5 above the fluid: no wall over the fluid's columns.
    assert not box_mask(wall, lower, [0.4, 0.8]).any()
    assert wall[:, 1].max() == pytest.approx(0.75)
    keys = lattice_keys(wall, lower, dx)
    assert len(key_set(keys)) == len(wall)


def test_extend_errors():
    box = ([0.0, 0.0], [0.4, 0.3], 0.1)
    with pytest.raises(ValueError, match="'-y'.*has a wall"):
        wall_layers(*box, layers=1, sides=["-y"], extend={"-y": 0.2})
    with pytest.raises(ValueError, match=r"extend\['\+y'\].*not a whole number of dx"):
        wall_layers(*box, layers=1, sides=["-y"], extend={"+y": 0.25})
    with pytest.raises(ValueError, match="unknown extend face '\\+z'"):
        wall_layers(*box, layers=1, sides=["-y"], extend={"+z": 0.2})
    with pytest.raises(ValueError, match=">= 0"):
        wall_layers(*box, layers=1, sides=["-y"], extend={"+y": -0.2})


def test_unknown_side_lists_valid_names_for_the_dimension():
    with pytest.raises(ValueError, match=r"unknown side\(s\) '-z' for dim=2; valid: -x, \+x, -y, \+y$"):
        wall_layers([0.0, 0.0], [1.0, 1.0], 0.1, layers=1, sides=["-x", "-z"])


@pytest.mark.parametrize("layers", [0, -1, 1.5, True, "2"])
def test_layers_must_be_positive_integer(layers):
    with pytest.raises(ValueError, match="layers"):
        wall_layers([0.0], [1.0], 0.1, layers=layers, sides=["-x"])


def test_box_mask_is_half_open():
    x = np.array([[0.0, 0.0], [1.0, 0.5], [0.5, 1.0], [0.999, 0.999], [-1e-12, 0.5]])
    assert box_mask(x, [0.0, 0.0], [1.0, 1.0]).tolist() == [True, False, False, True, False]
    with pytest.raises(ValueError, match=r"x must have shape \(n, dim\)"):
        box_mask(x, [0.0] * 3, [1.0] * 3)


# ---- load_particles ---------------------------------------------------------


def particles(n=5, dim=2, seed=3):
    rng = np.random.default_rng(seed)
    return {
        "x": rng.uniform(size=(n, dim)),
        "v": rng.normal(size=(n, dim)),
        "rho": rng.uniform(990.0, 1010.0, n),
        "m": np.full(n, 0.01),
    }


def write_csv(path, fields, columns=None, comment="# made by a test\n"):
    dim = fields["x"].shape[1]
    table = {"xyz"[a]: fields["x"][:, a] for a in range(dim)}
    if "v" in fields:
        table.update({"v" + "xyz"[a]: fields["v"][:, a] for a in range(dim)})
    table.update({k: fields[k] for k in ("rho", "m", "p") if k in fields})
    columns = columns or list(table)
    lines = [comment + ",".join(columns)]
    lines += [",".join(repr(float(table[c][i])) for c in columns) for i in range(len(fields["x"]))]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def assert_same(loaded, fields):
    assert set(loaded) == set(fields)
    for name, data in fields.items():
        assert loaded[name].dtype == np.float64
        np.testing.assert_array_equal(loaded[name], data)


def test_csv_round_trip_with_comments_and_blank_lines(tmp_path):
    fields = particles()
    path = write_csv(tmp_path / "p.csv", fields, comment="# header comment\n\n")
    assert_same(load_particles(path, dim=2), fields)


def test_csv_positions_only_in_3d(tmp_path):
    x = particles(dim=3)["x"]
    path = write_csv(tmp_path / "p.csv", {"x": x})
    assert_same(load_particles(path, dim=3), {"x": x})


def test_npz_round_trip(tmp_path):
    fields = particles()
    fields["p"] = np.linspace(0.0, 1.0, 5)
    np.savez(tmp_path / "p.npz", **fields)
    assert_same(load_particles(tmp_path / "p.npz", dim=2), fields)


def test_h5_round_trip_takes_the_named_set(tmp_path):
    fields = particles()
    path = tmp_path / "snap.h5"
    write_snapshot(path, {
        "fluid": {"id": np.arange(5), "x": fields["x"], "v": fields["v"]},
        "wall": {"id": np.arange(5, 8), "x": np.zeros((3, 2))},
    }, meta={})
    assert_same(load_particles(path, dim=2, set_name="fluid"), {"x": fields["x"], "v": fields["v"]})
    assert load_particles(path, dim=2, set_name="wall")["x"].shape == (3, 2)
    with pytest.raises(ValueError, match=r"snap\.h5: no set 'solid'; available sets: fluid, wall"):
        load_particles(path, dim=2, set_name="solid")
    with pytest.raises(ValueError, match="set_name is required.*fluid, wall"):
        load_particles(path, dim=2)
    with pytest.raises(ValueError, match=r"field 'x' must have shape \(n, dim\) with dim=3"):
        load_particles(path, dim=3, set_name="fluid")


def test_missing_file_and_unknown_suffix(tmp_path):
    with pytest.raises(ValueError, match=r"nope\.csv: no such file"):
        load_particles(tmp_path / "nope.csv", dim=2)
    (tmp_path / "p.txt").write_text("x,y\n0,0\n")
    with pytest.raises(ValueError, match=r"p\.txt: unsupported suffix '\.txt'; supported: \.csv, \.npz, \.h5"):
        load_particles(tmp_path / "p.txt", dim=2)
    with pytest.raises(ValueError, match="set_name applies to .h5"):
        load_particles(write_csv(tmp_path / "p.csv", particles()), dim=2, set_name="fluid")


def test_csv_column_errors(tmp_path):
    fields = particles()
    path = write_csv(tmp_path / "a.csv", fields, columns=["x", "vx", "vy", "rho"])
    with pytest.raises(ValueError, match=r"a\.csv: missing coordinate column\(s\) y$"):
        load_particles(path, dim=2)
    path = write_csv(tmp_path / "b.csv", fields, columns=["x", "y", "vx"])
    with pytest.raises(ValueError, match="velocity columns need all of vx, vy, got only vx"):
        load_particles(path, dim=2)
    path = write_csv(tmp_path / "c.csv", fields, columns=["x", "y", "rho"])
    with pytest.raises(ValueError, match=r"unknown column\(s\) y; allowed for dim=1: x, vx, rho, m, p$"):
        load_particles(path, dim=1)
    (tmp_path / "d.csv").write_text("# only a comment\n")
    with pytest.raises(ValueError, match="no header row"):
        load_particles(tmp_path / "d.csv", dim=2)


def test_csv_value_errors_name_line_and_column(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("# c\nx,y,rho\n0,0,1000\n0.1,abc,1000\n")
    with pytest.raises(ValueError, match=r"line 4, column 'y': 'abc' is not a number"):
        load_particles(path, dim=2)
    path.write_text("x,y,rho\n0,0,1000\n0.1,0\n")
    with pytest.raises(ValueError, match="line 3 has 2 values, the header names 3 columns"):
        load_particles(path, dim=2)
    path.write_text("x,y,rho\n0,0,1000\n0.1,0,1000\n# skipped\n0.2,0,nan\n0.3,inf,1000\n")
    with pytest.raises(ValueError, match=r"p\.csv: non-finite value in row 2 \(line 5\), column 'rho'"):
        load_particles(path, dim=2)


@pytest.mark.parametrize("name, value, message", [
    ("x", np.zeros((5, 3)), r"field 'x' must have shape \(n, dim\) with dim=2, got \(5, 3\)"),
    ("v", np.zeros(5), r"field 'v' must have shape \(n, dim\)"),
    ("rho", np.zeros((5, 1)), r"field 'rho' must have shape \(n,\)"),
    ("m", np.zeros(4), "field 'm' has 4 rows, 'x' has 5"),
    ("id", np.arange(5), r"unknown array\(s\) id; allowed: x, v, rho, m, p"),
])
def test_npz_shape_errors(tmp_path, name, value, message):
    fields = particles()
    fields[name] = value
    np.savez(tmp_path / "p.npz", **fields)
    with pytest.raises(ValueError, match=message):
        load_particles(tmp_path / "p.npz", dim=2)


def test_npz_non_finite_names_field_row_and_column(tmp_path):
    fields = particles()
    fields["v"][3, 1] = np.nan
    fields["v"][4, 0] = np.inf
    np.savez(tmp_path / "p.npz", **fields)
    with pytest.raises(ValueError, match=r"p\.npz: non-finite value in field 'v', row 3, column 1$"):
        load_particles(tmp_path / "p.npz", dim=2)
    fields = particles()
    fields["rho"][2] = -np.inf
    np.savez(tmp_path / "q.npz", **fields)
    with pytest.raises(ValueError, match=r"field 'rho', row 2$"):
        load_particles(tmp_path / "q.npz", dim=2)
    del fields["x"]
    np.savez(tmp_path / "r.npz", **fields)
    with pytest.raises(ValueError, match="no positions 'x'"):
        load_particles(tmp_path / "r.npz", dim=2)


def test_dim_must_be_one_to_three(tmp_path):
    path = write_csv(tmp_path / "p.csv", particles())
    with pytest.raises(ValueError, match=r"dim must be in 1..3, got 4"):
        load_particles(path, dim=4)


def test_header_only_files_give_empty_sets(tmp_path):
    (tmp_path / "p.csv").write_text("x,y,rho\n# no particles yet\n")
    loaded = load_particles(tmp_path / "p.csv", dim=2)
    assert loaded["x"].shape == (0, 2) and loaded["rho"].shape == (0,)
    np.savez(tmp_path / "p.npz", x=np.zeros((0, 2)), rho=np.zeros(0))
    assert load_particles(tmp_path / "p.npz", dim=2)["x"].shape == (0, 2)


def test_csv_tolerates_spaces_around_values_and_names(tmp_path):
    (tmp_path / "p.csv").write_text("x , y\n 0.5 , 1.5\n")
    np.testing.assert_array_equal(load_particles(tmp_path / "p.csv", dim=2)["x"], [[0.5, 1.5]])
