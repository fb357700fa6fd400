"""Export for ParaView: VTU + PVD and the XDMF index, read back by VTK (and ParaView)."""
import json
import os
import random
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np
import pytest
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonDataModel import VTK_VERTEX
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
from vtkmodules.vtkIOXML import vtkXMLGenericDataObjectReader, vtkXMLUnstructuredGridReader

from sphmpi.io import read_snapshot, write_snapshot
from sphmpi.io.export import (EXIT_INVALID, PVD_NAME, XDMF_NAME, XDMF_SIDECAR, export_command,
                              export_run)
from sphmpi.io.snapshot import list_snapshots, snapshot_name

try:  # the PyPI wheel has the Xdmf 2 reader only (no vtkXdmf3Reader)
    from vtkmodules.vtkIOXdmf2 import vtkXdmfReader
except ImportError:
    vtkXdmfReader = None

ROOT = Path(__file__).resolve().parents[2]
needs_xdmf = pytest.mark.skipif(vtkXdmfReader is None,
                                reason="this VTK build has no vtkXdmfReader (module vtkIOXdmf2)")


@pytest.fixture
def paraview():
    """Skip without pvbatch and xvfb-run, unless SPHMPI_REQUIRE_PARAVIEW=1 (CI's I/O job)."""
    if shutil.which("pvbatch") and shutil.which("xvfb-run"):
        return
    if os.environ.get("SPHMPI_REQUIRE_PARAVIEW") == "1":
        pytest.fail("SPHMPI_REQUIRE_PARAVIEW=1 but pvbatch or xvfb-run is missing "
                    "(apt-get install -y paraview xvfb)")
    pytest.skip("pvbatch or xvfb-run not installed (apt-get install -y paraview xvfb)")


@pytest.fixture(scope="module")
def run2d(tmp_path_factory):
    """A 5-step dam break with a snapshot every ~2 steps (fluid and wall sets)."""
    out = tmp_path_factory.mktemp("export") / "dam_break_2d"
    done = subprocess.run(
        [sys.executable, "-m", "sphmpi", "run", str(ROOT / "cases" / "dam_break_2d.toml"),
         "--out", str(out), "--set", "dx=0.0073", "--set", "output.interval=0.0001",
         "--max-steps", "5", "--quiet"], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert len(list_snapshots(out / "snapshots")) >= 3
    return out


def synthetic_run(folder, dim, *, steps=2):
    """Snapshots of dimension ``dim`` with ids out of order, assorted dtypes, a field only
    the fluid has, a boolean, and an empty third set."""
    rng = np.random.default_rng(dim)
    (folder / "snapshots").mkdir(parents=True)
    n_fluid, n_wall = 11, 5
    for k in range(steps):
        sets = {
            "wall": {"id": np.arange(n_fluid, n_fluid + n_wall)[::-1].copy(),
                     "x": rng.uniform(size=(n_wall, dim)), "v": np.zeros((n_wall, dim)),
                     "p": rng.normal(size=n_wall)},
            "fluid": {"id": rng.permutation(n_fluid), "x": rng.uniform(size=(n_fluid, dim)),
                      "v": rng.normal(size=(n_fluid, dim)), "p": rng.normal(size=n_fluid),
                      "kind": np.zeros(n_fluid, dtype=np.int8),
                      "nbrs": rng.integers(0, 40, n_fluid).astype(np.int32),
                      "m": rng.uniform(size=n_fluid).astype(np.float32),
                      "free": np.arange(n_fluid) % 3 == 0},
            "tracer": {"id": np.zeros(0, dtype=np.int64), "x": np.zeros((0, dim)),
                       "p": np.zeros(0)},
        }
        write_snapshot(folder / "snapshots" / snapshot_name(k), sets,
                       meta={"time": 0.125 * k, "step": 10 * k})
    return folder


# ----------------------------------------------------------------- reading back with VTK

def read_vtu(path):
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(path))
    reader.Update()
    grid = reader.GetOutput()
    data = grid.GetPointData()
    arrays = {data.GetArrayName(i): vtk_to_numpy(data.GetArray(i))
              for i in range(data.GetNumberOfArrays())}
    cells = {grid.GetCellType(i) for i in range(grid.GetNumberOfCells())}
    return vtk_to_numpy(grid.GetPoints().GetData()), arrays, grid.GetNumberOfCells(), cells


def read_xdmf(path):
    """{time: {set name: (points, arrays, number of cells)}} over every time step."""
    reader = vtkXdmfReader()
    reader.SetFileName(str(path))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    steps = {}
    for t in times:
        reader.UpdateTimeStep(t)
        output = reader.GetOutputDataObject(0)
        blocks = {}
        for b in range(output.GetNumberOfBlocks()):
            name = output.GetMetaData(b).Get(output.NAME()).split("[")[0]
            grid = output.GetBlock(b)
            data = grid.GetPointData()
            blocks[name] = (vtk_to_numpy(grid.GetPoints().GetData()),
                            {data.GetArrayName(i): vtk_to_numpy(data.GetArray(i))
                             for i in range(data.GetNumberOfArrays())},
                            grid.GetNumberOfCells())
        steps[t] = blocks
    return steps


def indexed(run):
    """The snapshots an index lists: one per time, the later file winning."""
    by_time = {read_snapshot(p).meta["time"]: p for p in list_snapshots(run / "snapshots")}
    return sorted(by_time.values())


def padded(a, width=3):
    a = np.asarray(a, dtype=float)
    a = a.reshape(len(a), -1)
    out = np.zeros((len(a), width))
    out[:, :a.shape[1]] = a
    return out


# ----------------------------------------------------------------- VTU and PVD

def test_each_vtu_holds_every_set_and_field_of_its_snapshot(run2d, tmp_path):
    written = export_run(run2d, out=tmp_path)
    snapshots = list_snapshots(run2d / "snapshots")
    assert [p.name for p in written] == [s.stem + ".vtu" for s in snapshots] + [PVD_NAME]
    for snapshot, vtu in zip(snapshots, written):
        snap = read_snapshot(snapshot, sort_by_id=True)
        fluid, wall = snap.sets["fluid"], snap.sets["wall"]
        points, arrays, n_cells, cell_types = read_vtu(vtu)
        n = len(fluid["id"]) + len(wall["id"])
        assert points.shape == (n, 3) and n_cells == n and cell_types == {VTK_VERTEX}
        assert set(arrays) == {"set", "id", "v", "rho", "p"}
        np.testing.assert_array_equal(points, padded(np.concatenate([fluid["x"], wall["x"]])))
        np.testing.assert_array_equal(arrays["set"], [0] * len(fluid["id"]) + [1] * len(wall["id"]))
        for field in ("id", "rho", "p"):
            np.testing.assert_array_equal(arrays[field], np.concatenate([fluid[field], wall[field]]))
        np.testing.assert_array_equal(arrays["v"], padded(np.concatenate([fluid["v"], wall["v"]])))
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]


def test_pvd_lists_every_snapshot_with_its_time(run2d, tmp_path):
    export_run(run2d, out=tmp_path)
    root = ET.parse(tmp_path / PVD_NAME).getroot()
    assert root.get("type") == "Collection"
    entries = root.find("Collection").findall("DataSet")
    snapshots = indexed(run2d)
    assert len(entries) == len(snapshots)
    for entry, snapshot in zip(entries, snapshots):
        snap = read_snapshot(snapshot)
        assert float(entry.get("timestep")) == snap.meta["time"]
        assert entry.get("file") == snapshot.stem + ".vtu"  # relative: the folder can move
        reader = vtkXMLGenericDataObjectReader()
        reader.SetFileName(str(tmp_path / entry.get("file")))
        reader.Update()
        grid = reader.GetOutputDataObject(0)
        assert grid.GetClassName() == "vtkUnstructuredGrid"
        assert grid.GetNumberOfPoints() == sum(len(s["id"]) for s in snap.sets.values())


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_vtu_pads_vectors_fills_missing_fields_and_sorts_by_id(dim, tmp_path):
    run = synthetic_run(tmp_path / "run", dim)
    export_run(run)  # default folder: run/export
    snap = read_snapshot(run / "snapshots" / snapshot_name(1), sort_by_id=True)
    fluid, wall = snap.sets["fluid"], snap.sets["wall"]
    points, arrays, n_cells, _ = read_vtu(run / "export" / "snapshot_000001.vtu")
    nf, nw = len(fluid["id"]), len(wall["id"])
    assert n_cells == nf + nw  # the empty set adds nothing
    np.testing.assert_array_equal(arrays["id"], np.arange(nf + nw))  # each set sorted by id
    np.testing.assert_array_equal(arrays["set"], [0] * nf + [1] * nw)
    np.testing.assert_array_equal(points, padded(np.concatenate([fluid["x"], wall["x"]])))
    np.testing.assert_array_equal(arrays["v"], padded(np.concatenate([fluid["v"], wall["v"]])))
    np.testing.assert_array_equal(arrays["nbrs"], np.concatenate([fluid["nbrs"], [-1] * nw]))
    assert arrays["kind"].dtype == np.int8 and arrays["m"].dtype == np.float32
    np.testing.assert_array_equal(arrays["m"][:nf], fluid["m"])
    assert np.isnan(arrays["m"][nf:]).all()
    np.testing.assert_array_equal(arrays["free"], np.concatenate([fluid["free"], [0] * nw]))


@pytest.mark.parametrize("fmt", ["vtu", "xdmf"])
def test_an_index_lists_each_time_once_the_later_snapshot_winning(fmt, tmp_path):
    run = synthetic_run(tmp_path / "run", 2, steps=2)
    final = run / "snapshots" / snapshot_name(2)  # a last step that was also an output time
    shutil.copy(run / "snapshots" / snapshot_name(1), final)
    index = export_run(run, fmt=fmt)[-1]
    files = [item.get("file") for item in ET.parse(index).iter("DataSet")] if fmt == "vtu" else \
        [grid.get("Name") for grid in ET.parse(index).iter("Grid") if grid.find("Time") is not None]
    assert [Path(f).stem for f in files] == ["snapshot_000000", "snapshot_000002"]


# ----------------------------------------------------------------- XDMF index

@needs_xdmf
def test_xdmf_index_reads_the_snapshot_data_in_place(run2d, tmp_path):
    written = export_run(run2d, fmt="xdmf", out=tmp_path)
    assert written == [tmp_path / XDMF_SIDECAR, tmp_path / XDMF_NAME]
    references = {item.text.split(":")[0] for item in ET.parse(written[-1]).iter("DataItem")
                  if item.get("Format") == "HDF"}
    snapshots = indexed(run2d)
    assert references == {XDMF_SIDECAR} | {os.path.relpath(s, tmp_path) for s in snapshots}
    largest = max(len(s["id"]) for p in snapshots for s in read_snapshot(p).sets.values())
    assert (tmp_path / XDMF_SIDECAR).stat().st_size < 8 * largest + 8192  # connectivity only
    steps = read_xdmf(written[-1])
    assert len(steps) == len(snapshots)
    for (t, blocks), snapshot in zip(sorted(steps.items()), snapshots):
        snap = read_snapshot(snapshot)  # the index sees the file order
        assert t == snap.meta["time"] and set(blocks) == {"fluid", "wall"}
        for name, fields in snap.sets.items():
            points, arrays, n_cells = blocks[name]
            assert n_cells == len(fields["id"]) and set(arrays) == {"id", "v", "rho", "p"}
            np.testing.assert_array_equal(points, padded(fields["x"]))
            np.testing.assert_array_equal(arrays["v"], padded(fields["v"]))
            for field in ("id", "rho", "p"):
                np.testing.assert_array_equal(arrays[field], fields[field])


@needs_xdmf
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_xdmf_index_in_every_dimension_and_dtype(dim, tmp_path):
    run = synthetic_run(tmp_path / "run", dim)
    index = export_run(run, fmt="xdmf")[-1]
    text = index.read_text()
    assert "field free (bool" in text  # left out, and said so in the index
    # The index keeps working after the run folder moves: every reference is relative.
    moved = shutil.move(run, tmp_path / "moved")
    steps = read_xdmf(Path(moved) / "export" / XDMF_NAME)
    assert sorted(steps) == [0.0, 0.125]
    snap = read_snapshot(Path(moved) / "snapshots" / snapshot_name(1))
    blocks = steps[0.125]
    assert set(blocks) == {"fluid", "wall"}  # the empty set has no grid
    for name, fields in snap.sets.items():
        if not len(fields["id"]):
            continue
        points, arrays, n_cells = blocks[name]
        assert n_cells == len(fields["id"])
        np.testing.assert_array_equal(points, padded(fields["x"]))
        assert set(arrays) == set(fields) - {"x", "free"}
        for field, values in arrays.items():  # VTK pads 2-component vectors to 3
            expected = fields[field].reshape(len(fields[field]), -1)
            got = values.reshape(len(values), -1)
            np.testing.assert_array_equal(got[:, :expected.shape[1]], expected)
            assert not got[:, expected.shape[1]:].any()


@needs_xdmf
@pytest.mark.parametrize("dim", [1, 2])
def test_xdmf_index_reads_through_a_master_file_of_virtual_datasets(dim, tmp_path):
    """The per-rank layout: rank files joined by HDF5 virtual datasets in the snapshot."""
    ranks = synthetic_run(tmp_path / "ranks", dim, steps=1)
    parts = [read_snapshot(ranks / "snapshots" / snapshot_name(0))]
    run = tmp_path / "run"
    (run / "snapshots" / "ranks").mkdir(parents=True)
    halves = []
    for r in range(2):  # split every set into two rank files
        sets = {name: {f: a[r::2] for f, a in fields.items()} for name, fields in parts[0].sets.items()}
        write_snapshot(run / "snapshots" / "ranks" / f"rank{r}.h5", sets, meta={"time": 0.5})
        halves.append(sets)
    master = run / "snapshots" / snapshot_name(0)
    with h5py.File(master, "w") as f:
        meta = f.create_group("meta")
        meta.attrs.update({"time": 0.5, "schema_version": 1, "json_keys": "[]"})
        for name, fields in parts[0].sets.items():
            for field, array in fields.items():
                if array.dtype == bool:
                    continue
                layout = h5py.VirtualLayout(shape=array.shape, dtype=array.dtype)
                start = 0
                for r, sets in enumerate(halves):
                    n = len(sets[name][field])
                    layout[start:start + n] = h5py.VirtualSource(
                        f"ranks/rank{r}.h5", f"particles/{name}/{field}", shape=sets[name][field].shape)
                    start += n
                f.create_virtual_dataset(f"particles/{name}/{field}", layout)
    index = export_run(run, fmt="xdmf")[-1]
    points, arrays, _ = read_xdmf(index)[0.5]["fluid"]
    joined = read_snapshot(master).sets["fluid"]
    np.testing.assert_array_equal(points, padded(joined["x"]))
    np.testing.assert_array_equal(arrays["p"], joined["p"])
    assert sorted(arrays["id"]) == sorted(parts[0].sets["fluid"]["id"])


# ----------------------------------------------------------------- bad input

def damaged_copy(run2d, folder):
    (folder / "snapshots").mkdir(parents=True)
    source = list_snapshots(run2d / "snapshots")[0]
    shutil.copy(source, folder / "snapshots" / source.name)
    bad = folder / "snapshots" / snapshot_name(7)
    bad.write_bytes(source.read_bytes()[:1500])  # a truncated file
    return bad


@pytest.mark.parametrize("fmt", ["vtu", "xdmf"])
@pytest.mark.parametrize("case", ["missing folder", "no snapshots", "damaged file", "not a snapshot"])
def test_bad_input_gives_one_line_naming_it_and_a_nonzero_status(case, fmt, run2d, tmp_path, capsys):
    folder = tmp_path / "run"
    if case == "missing folder":
        named = folder
    elif case == "no snapshots":
        (folder / "snapshots").mkdir(parents=True)
        named = folder / "snapshots"
    elif case == "damaged file":
        named = damaged_copy(run2d, folder)
    else:
        (folder / "snapshots").mkdir(parents=True)
        named = folder / "snapshots" / snapshot_name(0)
        with h5py.File(named, "w") as f:
            f["data"] = np.zeros(3)
    assert export_command(folder, fmt, None) == EXIT_INVALID
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("sphmpi export: ") and str(named) in lines[0]


def test_unknown_format_is_refused(run2d, capsys):
    assert export_command(run2d, "vtk", None) == EXIT_INVALID
    assert capsys.readouterr().err.strip() == (
        "sphmpi export: unknown export format 'vtk'; choose one of vtu, xdmf")


def test_a_failed_export_keeps_the_previous_index(run2d, tmp_path, capsys):
    folder = tmp_path / "run"
    shutil.copytree(run2d, folder)
    assert export_command(folder, "vtu", None) == 0
    assert capsys.readouterr().out.startswith(
        f"sphmpi export: {len(list_snapshots(folder / 'snapshots'))} snapshot(s) -> ")
    before = (folder / "export" / PVD_NAME).read_bytes()
    damaged_copy(run2d, tmp_path / "other")
    shutil.copy(tmp_path / "other" / "snapshots" / snapshot_name(7), folder / "snapshots")
    assert export_command(folder, "vtu", None) == EXIT_INVALID
    assert (folder / "export" / PVD_NAME).read_bytes() == before
    assert not [p for p in (folder / "export").iterdir() if ".tmp-" in p.name]


# ----------------------------------------------------------------- ParaView itself

PARAVIEW_CHECK = r'''
import json, sys
from paraview import servermanager
from paraview.simple import PVDReader, Xdmf3ReaderS

def last_step(reader):
    reader.UpdatePipelineInformation()
    times = list(reader.TimestepValues)
    reader.UpdatePipeline(times[-1])
    data = servermanager.Fetch(reader)
    blocks, it = [], None
    if data.IsA("vtkCompositeDataSet"):
        it = data.NewIterator()
        it.InitTraversal()
        while not it.IsDoneWithTraversal():
            blocks.append(it.GetCurrentDataObject())
            it.GoToNextItem()
    else:
        blocks = [data]
    out = []
    for b in blocks:
        pd = b.GetPointData()
        arrays = {pd.GetArrayName(i): [pd.GetArray(i).GetTuple(k)
                                       for k in range(b.GetNumberOfPoints())]
                  for i in range(pd.GetNumberOfArrays())}
        out.append({"points": [b.GetPoint(k) for k in range(b.GetNumberOfPoints())],
                    "cells": b.GetNumberOfCells(), "arrays": arrays})
    return {"times": times, "blocks": out}

print("RESULT " + json.dumps({"pvd": last_step(PVDReader(FileName=sys.argv[1])),
                              "xdmf": last_step(Xdmf3ReaderS(FileName=[sys.argv[2]]))}))
'''


def test_paraview_opens_the_vtu_series_and_the_xdmf_index(paraview, run2d, tmp_path):
    pvd = export_run(run2d, out=tmp_path)[-1]
    xmf = export_run(run2d, fmt="xdmf", out=tmp_path)[-1]
    script = tmp_path / "check.py"
    script.write_text(PARAVIEW_CHECK)
    display = str(random.randint(100, 9999))  # first display tried (see render_paraview.py)
    done = subprocess.run(["xvfb-run", "-a", "-n", display, "pvbatch", str(script), str(pvd),
                           str(xmf)],
                          capture_output=True, text=True, timeout=300)
    line = next((s for s in done.stdout.splitlines() if s.startswith("RESULT ")), None)
    assert line, done.stdout[-2000:] + done.stderr[-2000:]
    seen = json.loads(line[len("RESULT "):])
    snapshots = indexed(run2d)
    times = [read_snapshot(s).meta["time"] for s in snapshots]
    assert seen["pvd"]["times"] == times and seen["xdmf"]["times"] == times
    sorted_last, last = read_snapshot(snapshots[-1], sort_by_id=True), read_snapshot(snapshots[-1])
    (grid,) = seen["pvd"]["blocks"]
    fluid, wall = sorted_last.sets["fluid"], sorted_last.sets["wall"]
    assert grid["cells"] == len(fluid["id"]) + len(wall["id"])
    np.testing.assert_array_equal(grid["points"], padded(np.concatenate([fluid["x"], wall["x"]])))
    np.testing.assert_array_equal(np.ravel(grid["arrays"]["p"]), np.concatenate([fluid["p"], wall["p"]]))
    assert set(grid["arrays"]) == {"set", "id", "v", "rho", "p"}
    for block, name in zip(seen["xdmf"]["blocks"], ["fluid", "wall"]):
        fields = last.sets[name]
        assert block["cells"] == len(fields["id"])
        np.testing.assert_array_equal(block["points"], padded(fields["x"]))
        np.testing.assert_array_equal(np.ravel(block["arrays"]["p"]), fields["p"])
        np.testing.assert_array_equal(block["arrays"]["v"], fields["v"])  # 2 components


def test_render_tool_draws_the_last_snapshot_with_paraview(paraview, run2d, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(run2d, run, ignore=shutil.ignore_patterns("export"))
    png = tmp_path / "p.png"
    done = subprocess.run([sys.executable, str(ROOT / "tools" / "render_paraview.py"), str(run),
                           "--field", "p", "--out", str(png), "--width", "400"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.startswith("ParaView 5.") and str(png) in done.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (run / "export" / PVD_NAME).is_file()  # exported first, as it was missing
    bad = subprocess.run([sys.executable, str(ROOT / "tools" / "render_paraview.py"), str(run),
                          "--field", "nope"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "field 'nope' is not in" in bad.stderr
