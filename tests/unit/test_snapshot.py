"""Snapshot files: round trip, validation, crash safety, naming."""
import json
import math
import os
import tracemalloc
from collections.abc import Mapping

import h5py
import numpy as np
import pytest

import sphmpi
from sphmpi.io import read_snapshot, write_snapshot
from sphmpi.fields import ParticleSet, Rows
from sphmpi.io.snapshot import SCHEMA_VERSION, list_snapshots, snapshot_name
from sphmpi.io.writers import GatherWriter
from sphmpi.parallel.comm import SerialComm


def make_sets(rng, n_fluid=7, n_wall=4):
    # "wall" first: the reader must keep the written order, not sort by name.
    return {
        "wall": {
            "x": rng.uniform(size=(n_wall, 2)),
            "id": np.arange(100, 100 + n_wall, dtype=np.int64),
            "m": np.full(n_wall, 0.25, dtype=np.float32),
        },
        "fluid": {
            "id": rng.permutation(n_fluid).astype(np.int64),
            "x": rng.uniform(size=(n_fluid, 2)),
            "v": rng.normal(size=(n_fluid, 2)),
            "rho": rng.uniform(990.0, 1010.0, n_fluid),
            "tag": np.arange(n_fluid, dtype=np.int32),
            "free_surface": np.arange(n_fluid) % 2 == 0,
        },
    }


META = {
    "scene": {"name": "dambreak", "domain": {"lower": [0, 0], "upper": [4.0, 3.0]}, "terms": ["eos.tait"]},
    "plan_stages": [["rho", "p"], ["a"]],
    "time": 0.125,
    "step": 42,
    "case": "dambreak_2d",
    "converged": True,
    "gravity": np.array([0.0, -9.81]),
    "dt": np.float32(1.5e-4),
    "rank_count": np.int64(3),
    "restart_of": None,
    "cell_shape": (3, 4),
    "with_quote": 'say "hi" {not json}',
}


def test_round_trip_keeps_sets_fields_dtypes_and_meta(tmp_path):
    rng = np.random.default_rng(0)
    sets = make_sets(rng)
    path = tmp_path / snapshot_name(3)
    write_snapshot(path, sets, meta=META)
    snap = read_snapshot(path)

    assert list(snap.sets) == ["wall", "fluid"]
    for set_name, fields in sets.items():
        assert list(snap.sets[set_name]) == list(fields)
        for field, data in fields.items():
            got = snap.sets[set_name][field]
            assert got.dtype == data.dtype and got.shape == data.shape, (set_name, field)
            np.testing.assert_array_equal(got, data)

    meta = dict(snap.meta)
    assert meta.pop("schema_version") == SCHEMA_VERSION
    assert meta.pop("sphmpi_version") == sphmpi.__version__
    np.testing.assert_array_equal(meta.pop("gravity"), META["gravity"])
    expected = {key: value for key, value in META.items() if key != "gravity"}
    expected["cell_shape"] = [3, 4]  # tuples come back as JSON lists
    assert meta == expected
    assert type(meta["step"]) is int and type(meta["converged"]) is bool
    assert meta["dt"] == pytest.approx(1.5e-4, rel=1e-6)


def test_nested_meta_is_a_json_attribute_and_nan_survives(tmp_path):
    path = tmp_path / "s.h5"
    fields = {"id": np.arange(2), "x": np.zeros((2, 3))}
    write_snapshot(path, {"fluid": fields}, meta={"scene": {"c0": 20.0, "limit": math.nan}})
    with h5py.File(path, "r") as f:
        text = f["meta"].attrs["scene"]
    assert isinstance(text, str) and json.loads(text)["c0"] == 20.0
    assert math.isnan(read_snapshot(path).meta["scene"]["limit"])


def test_gzip_compression_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    sets = make_sets(rng, n_fluid=500)
    sets["empty"] = {"id": np.zeros(0, dtype=np.int64), "x": np.zeros((0, 2))}
    path = tmp_path / "c.h5"
    write_snapshot(path, sets, meta={}, compression="gzip")
    with h5py.File(path, "r") as f:
        dataset = f["particles/fluid/x"]
        assert dataset.compression == "gzip" and dataset.chunks[1:] == (2,)
    snap = read_snapshot(path)
    np.testing.assert_array_equal(snap.sets["fluid"]["v"], sets["fluid"]["v"])
    assert snap.sets["empty"]["x"].shape == (0, 2)
    with pytest.raises(ValueError, match="compression"):
        write_snapshot(tmp_path / "d.h5", sets, meta={}, compression="lzf")


def test_sort_by_id_reorders_every_field_consistently(tmp_path):
    rng = np.random.default_rng(2)
    sets = make_sets(rng)
    path = tmp_path / "s.h5"
    write_snapshot(path, sets, meta={})
    written = sets["fluid"]
    assert not np.all(np.diff(written["id"]) > 0)  # the test needs an unsorted set

    unsorted = read_snapshot(path).sets["fluid"]
    np.testing.assert_array_equal(unsorted["id"], written["id"])
    fluid = read_snapshot(path, sort_by_id=True).sets["fluid"]
    order = np.argsort(written["id"])
    np.testing.assert_array_equal(fluid["id"], np.arange(len(order)))
    for field in written:
        np.testing.assert_array_equal(fluid[field], written[field][order])


@pytest.mark.parametrize("missing", ["id", "x"])
def test_missing_required_field_names_the_set(tmp_path, missing):
    sets = make_sets(np.random.default_rng(3))
    del sets["wall"][missing]
    path = tmp_path / "s.h5"
    with pytest.raises(ValueError, match=f"set 'wall' lacks required field.*{missing}"):
        write_snapshot(path, sets, meta={})
    assert list(tmp_path.iterdir()) == []


def test_mismatched_lengths_name_set_and_field(tmp_path):
    sets = make_sets(np.random.default_rng(4))
    sets["fluid"]["rho"] = sets["fluid"]["rho"][:-1]
    with pytest.raises(ValueError, match="set 'fluid' field 'rho' has 6 rows"):
        write_snapshot(tmp_path / "s.h5", sets, meta={})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("meta", "message"),
    [
        ({"schema_version": 2}, "reserved"),
        ({"json_keys": "[]"}, "reserved"),
        ({"solver": object()}, "meta\\['solver'\\] has unsupported type"),
        ({"scene": {"bad": object()}}, "meta\\['scene'\\] cannot be stored as JSON"),
        ({"big": 2**70}, "64 bits"),
    ],
)
def test_bad_meta_is_rejected_before_writing(tmp_path, meta, message):
    fields = {"id": np.arange(2), "x": np.zeros((2, 2))}
    with pytest.raises(ValueError, match=message):
        write_snapshot(tmp_path / "s.h5", {"fluid": fields}, meta=meta)
    assert list(tmp_path.iterdir()) == []


def test_non_numeric_field_and_bad_names_are_rejected(tmp_path):
    fields = {"id": np.arange(2), "x": np.zeros((2, 2)), "label": np.array(["a", "b"])}
    with pytest.raises(ValueError, match="set 'fluid' field 'label' has non-numeric dtype"):
        write_snapshot(tmp_path / "s.h5", {"fluid": fields}, meta={})
    with pytest.raises(ValueError, match="invalid set name"):
        write_snapshot(tmp_path / "s.h5", {"a/b": fields}, meta={})


class SimulatedCrash(Exception):
    pass


@pytest.mark.parametrize("error", [SimulatedCrash, KeyboardInterrupt])
@pytest.mark.parametrize("previous", [True, False])
def test_crash_midway_leaves_previous_file_and_no_temporary(tmp_path, monkeypatch, error, previous):
    rng = np.random.default_rng(5)
    path = tmp_path / snapshot_name(7)
    old_sets = make_sets(rng, n_fluid=3)
    if previous:
        write_snapshot(path, old_sets, meta={"step": 1})

    real_create_dataset = h5py.Group.create_dataset
    calls = []

    def create_dataset_then_crash(self, *args, **kwargs):
        calls.append(args[0])
        if len(calls) == 4:  # after some datasets are in the file
            raise error("writer died")
        return real_create_dataset(self, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", create_dataset_then_crash)
    with pytest.raises(error, match="writer died"):
        write_snapshot(path, make_sets(rng, n_fluid=9), meta={"step": 2})
    monkeypatch.undo()

    assert len(calls) == 4
    assert [entry.name for entry in tmp_path.iterdir()] == ([path.name] if previous else [])
    if previous:
        snap = read_snapshot(path)
        assert snap.meta["step"] == 1
        np.testing.assert_array_equal(snap.sets["fluid"]["x"], old_sets["fluid"]["x"])


def test_successful_write_replaces_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "s.h5"
    fields = {"id": np.arange(2), "x": np.zeros((2, 2))}
    write_snapshot(path, {"fluid": fields}, meta={"step": 1})
    write_snapshot(path, {"fluid": fields}, meta={"step": 2})
    assert [entry.name for entry in tmp_path.iterdir()] == ["s.h5"]
    assert read_snapshot(path).meta["step"] == 2
    with pytest.raises(FileNotFoundError, match="no_such_dir"):
        write_snapshot(tmp_path / "no_such_dir" / "s.h5", {"fluid": fields}, meta={})


def test_reading_a_file_that_is_not_a_snapshot_names_the_path(tmp_path):
    missing = tmp_path / "missing.h5"
    with pytest.raises(ValueError, match="missing.h5"):
        read_snapshot(missing)

    text = tmp_path / "notes.h5"
    text.write_text("not hdf5")
    with pytest.raises(ValueError, match="notes.h5 is not a readable HDF5 file"):
        read_snapshot(text)

    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["particles/fluid/x"] = np.zeros((2, 2))
    with pytest.raises(ValueError, match="foreign.h5 is not a sphmpi snapshot"):
        read_snapshot(foreign)

    with h5py.File(foreign, "a") as f:
        f.create_group("meta").attrs["step"] = 3  # /meta without schema_version
    with pytest.raises(ValueError, match="foreign.h5 is not a sphmpi snapshot"):
        read_snapshot(foreign)


def test_newer_schema_version_is_refused(tmp_path):
    path = tmp_path / "future.h5"
    write_snapshot(path, {"fluid": {"id": np.arange(1), "x": np.zeros((1, 2))}}, meta={})
    with h5py.File(path, "a") as f:
        f["meta"].attrs["schema_version"] = SCHEMA_VERSION + 1
    with pytest.raises(ValueError, match=f"schema_version {SCHEMA_VERSION + 1}, newer than"):
        read_snapshot(path)


def test_snapshot_name():
    assert snapshot_name(42) == "snapshot_000042.h5"
    assert snapshot_name(np.int64(0)) == "snapshot_000000.h5"
    assert snapshot_name(1234567) == "snapshot_1234567.h5"
    for bad in (-1, 1.0, True, "3"):
        with pytest.raises(ValueError, match="non-negative integer"):
            snapshot_name(bad)


def test_list_snapshots_sorts_by_index_and_ignores_temporaries(tmp_path):
    for index in (10, 2, 1_000_000, 999_999):
        (tmp_path / snapshot_name(index)).touch()
    (tmp_path / f".{snapshot_name(11)}.tmp-{os.getpid()}").touch()
    (tmp_path / "snapshot_3.h5").touch()  # not the project's naming
    (tmp_path / "snapshot_000004.h5.bak").touch()
    (tmp_path / "run_card.json").touch()
    (tmp_path / snapshot_name(5)).mkdir()
    assert [p.name for p in list_snapshots(tmp_path)] == [
        snapshot_name(2), snapshot_name(10), snapshot_name(999_999), snapshot_name(1_000_000)
    ]
    assert list_snapshots(tmp_path / snapshot_name(5)) == []
    with pytest.raises(ValueError, match="nowhere"):
        list_snapshots(tmp_path / "nowhere")


class MadeWhenRead(Mapping):
    """Fields made (copied) when read, as :class:`sphmpi.fields.Rows` does."""

    def __init__(self, fields):
        self.fields = fields

    def __getitem__(self, name):
        return self.fields[name].copy()

    def __contains__(self, name):
        return name in self.fields

    def __iter__(self):
        return iter(self.fields)

    def __len__(self):
        return len(self.fields)


@pytest.mark.parametrize("how", ["write_snapshot", "gather writer"])
def test_a_set_made_when_read_is_written_holding_a_few_fields_not_all(tmp_path, how):
    """Twelve fields of 800 kB: the allocations at the write's peak (numpy's, which
    tracemalloc sees) stay under six fields' worth, against twelve for a writer that
    reads the whole set first.  The gathering writer holds the ids and their order
    besides the field read, its gathered copy and its id-ordered copy."""
    n, names = 100_000, [f"f{k}" for k in range(10)]
    rng = np.random.default_rng(8)
    fields = {"id": rng.permutation(n).astype(np.int64), "x": rng.random((n, 1))}
    fields.update({name: rng.random(n) for name in names})
    path = tmp_path / "s.h5"
    tracemalloc.start()
    try:
        if how == "write_snapshot":
            write_snapshot(path, {"fluid": MadeWhenRead(fields)}, meta={})
        else:
            GatherWriter(SerialComm()).write(path, {"fluid": MadeWhenRead(fields)}, meta={})
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 6 * 8 * n, f"{peak / (8 * n):.1f} fields' worth held at once"
    snap = read_snapshot(path, sort_by_id=True)
    order = np.argsort(fields["id"])
    for field, data in fields.items():
        np.testing.assert_array_equal(snap.sets["fluid"][field], data[order])


def test_rows_copy_a_field_when_read_and_apply_its_change():
    particles = ParticleSet(["id", "x", "rho"], 5, 2)
    particles["id"][:] = np.arange(5) + 10
    particles["x"][:] = np.arange(10.0).reshape(5, 2)
    rows = Rows(particles, np.array([4, 1]), ["id", "x", "v"], {"x": lambda x: -x})
    assert list(rows) == ["id", "x"] and len(rows) == 2   # v is not allocated
    assert "x" in rows and "v" not in rows and "rho" not in rows
    ids = rows["id"]
    np.testing.assert_array_equal(ids, [14, 11])
    ids[0] = 0                                             # a copy, not a view
    assert particles["id"][4] == 14
    np.testing.assert_array_equal(rows["x"], [[-8.0, -9.0], [-2.0, -3.0]])
    with pytest.raises(KeyError):
        rows["rho"]                                        # allocated, not named
