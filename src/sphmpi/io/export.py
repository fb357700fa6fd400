"""Snapshots for ParaView: VTU files with a PVD series, or an XDMF index.

``fmt="vtu"`` converts every snapshot into one ``snapshot_NNNNNN.vtu`` written
by meshio (one vertex cell per particle, every field as point data) and lists
them with their times in ``snapshots.pvd``, which ParaView opens as one series.
All particle sets of a snapshot go into one file, set after set (``fluid``,
``wall``, then any others by name), each sorted by ``id``; the integer point
field ``set`` tells them apart (``SET_CODES``: 0 fluid, 1 wall, further sets
2, 3, ... by name), so one series, one colour map and a Threshold on ``set``
cover every case. Points and vector fields of 1-D and 2-D runs are padded to
three components with zeros, as VTK expects; a field one set lacks is filled
with NaN (integers: -1); booleans become ``uint8``.

``fmt="xdmf"`` writes ``snapshots.xmf`` (Xdmf 3), a temporal collection over
the snapshots, each a spatial collection with one grid per set whose geometry
and attributes reference the snapshot datasets
(``../snapshots/snapshot_NNNNNN.h5:/particles/<set>/<field>``, paths relative
to the index) instead of copying them: for runs too large to convert. The
small sidecar ``snapshots_index.h5`` holds what the snapshots lack: the
connectivity ``0 .. n-1`` of the vertex cells (one array, sliced per grid) and,
in 1-D only, the positions as ``(n, 3)`` HDF5 virtual datasets that map the
snapshots' ``x`` and fill the other columns with zeros (ParaView 5.11's Xdmf3
reader crashes on ``X_Y_Z`` geometry and on Function items, so neither pads 1-D
positions). Vectors keep their stored components (2 in 2-D: ParaView's Xdmf3
reader keeps two, VTK's Xdmf2 reader pads to three); 1-D vectors are scalars.
Boolean and complex fields have no Xdmf number type and are left out.

Checked with ParaView 5.11.0 (Debian 12 ``paraview``, ``Xdmf3ReaderS`` and
``Xdmf3ReaderT``, HDF5 1.10) and with VTK 9.7.2 from PyPI (``vtkXdmfReader``,
Xdmf 2; the wheel has no Xdmf3 reader). VTKHDF was not chosen: ParaView 5.11
reads no time series from it, and it needs 3-component points, which the
snapshots do not store in 1-D and 2-D.

Two snapshots with the same time (a run's last step that is also an output
time) appear once in the index, the later file winning: readers merge equal
times. Every file is written under a temporary name and renamed when complete; the
``.pvd``/``.xmf`` index is written last, so an interrupted or failed export
never replaces a complete index with a partial one. Snapshots are read one at
a time.
"""
from __future__ import annotations

import os
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import numpy as np

from sphmpi.io.snapshot import list_snapshots, read_snapshot

FORMATS = ("vtu", "xdmf")
SET_CODES = {"fluid": 0, "wall": 1}
"""Value of the point field ``set`` for the standard sets; others follow by name."""
SET_FIELD = "set"
DEFAULT_DIR = "export"
"""Output folder inside the run folder when ``out`` is not given."""
PVD_NAME = "snapshots.pvd"
XDMF_NAME = "snapshots.xmf"
XDMF_SIDECAR = "snapshots_index.h5"
EXIT_INVALID = 2
"""Exit status of :func:`export_command` on bad input (the CLI's code for it)."""
# What h5py raises for damaged data (read_snapshot already turns bad files into ValueError).
_READ_ERRORS = (ValueError, OSError, KeyError, RuntimeError)


class ExportError(ValueError):
    """Bad input for an export: missing folder, no snapshots, a damaged file."""


def export_run(run_dir, *, fmt="vtu", out=None):
    """Export every snapshot of a run for ParaView.

    Parameters
    ----------
    run_dir : str or os.PathLike
        A run's output folder (holding ``snapshots/``), or a snapshot folder itself.
    fmt : {"vtu", "xdmf"}
        VTU copies with a ``.pvd`` series, or an XDMF index over the HDF5 files.
    out : str or os.PathLike, optional
        Folder to write into (created); default ``run_dir/export``.

    Returns
    -------
    list[pathlib.Path]
        Files written, the index (``.pvd`` or ``.xmf``) last.

    Raises
    ------
    ExportError
        On an unknown ``fmt``, a missing folder, no snapshots or a snapshot that
        cannot be read; the message names the folder or file.
    """
    if fmt not in FORMATS:
        raise ExportError(f"unknown export format {fmt!r}; choose one of {', '.join(FORMATS)}")
    run_dir = Path(run_dir)
    snapshots = find_snapshots(run_dir)
    out = Path(out) if out is not None else run_dir / DEFAULT_DIR
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ExportError(f"cannot create output folder {out}: {error.strerror}") from None
    if fmt == "vtu":
        return _export_vtu(snapshots, out)
    return _export_xdmf(snapshots, out)


def export_command(run_dir, fmt="vtu", out=None):
    """Body of ``sphmpi export``: export, print one line, return the exit status.

    Prints a summary to stdout and returns 0, or prints one line naming the bad
    folder or file to stderr and returns :data:`EXIT_INVALID`.
    """
    start = time.perf_counter()
    try:
        written = export_run(run_dir, fmt=fmt, out=out)
    except ExportError as error:
        print(f"sphmpi export: {' '.join(str(error).split())}", file=sys.stderr)  # one line
        return EXIT_INVALID
    count = len(find_snapshots(run_dir))
    print(f"sphmpi export: {count} snapshot(s) -> {written[-1]} "
          f"({time.perf_counter() - start:.2f} s)")
    return 0


def find_snapshots(run_dir):
    """Snapshot files of a run folder (or of a snapshot folder itself), sorted by index.

    Raises
    ------
    ExportError
        If the folder does not exist or holds no snapshots.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ExportError(f"run folder {run_dir} does not exist")
    folder = run_dir / "snapshots" if (run_dir / "snapshots").is_dir() else run_dir
    files = list_snapshots(folder)
    if not files:
        raise ExportError(f"no snapshot_NNNNNN.h5 files in {folder}")
    return files


def _ordered_sets(names):
    """Set names in file order: the standard sets first, then the others by name."""
    standard = [name for name in SET_CODES if name in names]
    return standard + sorted(name for name in names if name not in SET_CODES)


def _set_codes(names):
    extra = sorted(name for name in names if name not in SET_CODES)
    return {**SET_CODES, **{name: len(SET_CODES) + k for k, name in enumerate(extra)}}


def _replace_atomically(path, write):
    """Call ``write(tmp)`` for a temporary sibling of ``path``, then rename it to ``path``."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


# ---------------------------------------------------------------- VTU + PVD

def _export_vtu(snapshots, out):
    import meshio  # only this format needs it

    written, series = [], []
    for path in snapshots:
        mesh, stamp = _particle_mesh(path, meshio)
        target = out / (path.stem + ".vtu")
        _replace_atomically(target, lambda tmp: meshio.write(tmp, mesh, file_format="vtu",
                                                             binary=True, compression="zlib"))
        written.append(target)
        series.append((stamp, target))
    index = out / PVD_NAME
    _replace_atomically(index, lambda tmp: _write_pvd(tmp, _one_per_time(series), out))
    return [*written, index]


def _particle_mesh(path, meshio):
    """(meshio.Mesh of all sets of one snapshot, its time)."""
    try:
        snap = read_snapshot(path, sort_by_id=True)
    except ValueError as error:  # names the file already
        raise ExportError(str(error)) from None
    except _READ_ERRORS as error:
        raise ExportError(f"cannot read snapshot {path}: {error}") from None
    stamp = snap.meta.get("time")
    if not isinstance(stamp, (int, float)):
        raise ExportError(f"snapshot {path} has no numeric time in /meta")
    order = _ordered_sets(snap.sets)
    codes = _set_codes(order)
    dim = snap.sets[order[0]]["x"].shape[1] if order else 3
    counts = [len(snap.sets[name]["x"]) for name in order]
    points = np.zeros((sum(counts), 3))
    if order:
        points[:, :dim] = np.concatenate([snap.sets[name]["x"] for name in order])
    point_data = {SET_FIELD: np.repeat(np.array([codes[n] for n in order], dtype=np.int32),
                                       counts)}
    names = []
    for name in order:
        if SET_FIELD in snap.sets[name]:
            raise ExportError(f"snapshot {path}: set '{name}' has a field named '{SET_FIELD}', "
                              "which the export reserves for the set code")
        names += [field for field in snap.sets[name] if field != "x" and field not in names]
    for field in names:
        parts = [snap.sets[name].get(field) for name in order]
        point_data[field] = _joined(parts, counts, dim, f"snapshot {path}: field '{field}'")
    cells = [("vertex", np.arange(len(points)).reshape(-1, 1))] if len(points) else []
    # The time lives in the .pvd: meshio's VTU writer drops field data such as TimeValue.
    mesh = meshio.Mesh(points, cells, point_data=point_data)
    return mesh, float(stamp)


def _joined(parts, counts, dim, what):
    """One point-data array from the sets' arrays (None where a set lacks the field)."""
    shaped = [None if a is None else _vtk_shaped(a, dim) for a in parts]
    present = [a for a in shaped if a is not None]
    tails = {a.shape[1:] for a in present}
    if len(tails) > 1:
        raise ExportError(f"{what} has different shapes in different sets: {sorted(tails)}")
    dtype = np.result_type(*present)
    if dtype.kind == "c":
        raise ExportError(f"{what} is complex, which VTK cannot store")
    fill = np.nan if dtype.kind == "f" else (-1 if dtype.kind == "i" else 0)
    tail = present[0].shape[1:]
    return np.concatenate([np.full((n, *tail), fill, dtype=dtype) if a is None else a
                           for a, n in zip(shaped, counts)]).astype(dtype, copy=False)


def _vtk_shaped(array, dim):
    if array.dtype.kind == "b":
        array = array.astype(np.uint8)
    if array.ndim == 2 and array.shape[1] == dim and dim < 3:  # a vector: pad to x, y, z
        padded = np.zeros((len(array), 3), dtype=array.dtype)
        padded[:, :dim] = array
        return padded
    if array.ndim > 2:  # tensors: VTK wants flat components
        return array.reshape(len(array), -1)
    return array


def _one_per_time(entries):
    """``(time, ...)`` entries with each time once, the later entry winning, in order.

    A run can write two snapshots at one time (an output time that is also its last
    step); readers merge equal times, so the index lists only the later file.
    """
    last = {entry[0]: k for k, entry in enumerate(entries)}
    return [entry for k, entry in enumerate(entries) if last[entry[0]] == k]


def _write_pvd(tmp, series, out):
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    root.append(ET.Comment(" point field 'set': "
                           + ", ".join(f"{code} {name}" for name, code in SET_CODES.items())
                           + "; further sets follow by name "))
    collection = ET.SubElement(root, "Collection")
    for stamp, path in series:
        ET.SubElement(collection, "DataSet", timestep=repr(stamp), group="", part="0",
                      file=os.path.relpath(path, out).replace(os.sep, "/"))
    _write_xml(tmp, root)


def _write_xml(path, root):
    ET.indent(root)
    with open(path, "wb") as handle:
        ET.ElementTree(root).write(handle, encoding="utf-8", xml_declaration=True)
        handle.write(b"\n")


# ---------------------------------------------------------------- XDMF index

_NUMBER_TYPES = {  # (dtype kind, itemsize) -> Xdmf NumberType
    ("f", 4): "Float", ("f", 8): "Float",
    ("i", 1): "Char", ("i", 2): "Short", ("i", 4): "Int", ("i", 8): "Int",
    ("u", 1): "UChar", ("u", 2): "UShort", ("u", 4): "UInt", ("u", 8): "UInt",
}


def _export_xdmf(snapshots, out):
    # Metadata only, no particle data; one snapshot per time (see _one_per_time).
    kept = _one_per_time([(*_layout(path), path) for path in snapshots])
    snapshots = [path for _, _, path in kept]
    layouts = [(stamp, sets) for stamp, sets, _ in kept]
    largest = max([n for _, sets in layouts for n, _, _ in sets.values()], default=0)
    sidecar = out / XDMF_SIDECAR
    geometry = {}  # (snapshot, set) -> sidecar dataset path of padded 1-D positions

    def write_sidecar(tmp):
        with h5py.File(tmp, "w") as f:
            f.create_dataset("iota", data=np.arange(max(largest, 1), dtype=np.int64))
            for path, (_, sets) in zip(snapshots, layouts):
                for name, (n, dim, _) in sets.items():
                    if dim == 1 and n:
                        layout = h5py.VirtualLayout(shape=(n, 3), dtype="f8")
                        # Relative to the sidecar: HDF5 looks there for the source.
                        source = os.path.relpath(path, out).replace(os.sep, "/")
                        layout[:, 0:1] = h5py.VirtualSource(source, f"particles/{name}/x",
                                                            shape=(n, 1))
                        key = f"geometry/{path.stem}/{name}"
                        f.create_virtual_dataset(key, layout, fillvalue=0.0)
                        geometry[path, name] = key

    _replace_atomically(sidecar, write_sidecar)
    root = ET.Element("Xdmf", Version="3.0")
    series = ET.SubElement(ET.SubElement(root, "Domain"), "Grid", Name="particles",
                           GridType="Collection", CollectionType="Temporal")
    for path, (stamp, sets) in zip(snapshots, layouts):
        step = ET.SubElement(series, "Grid", Name=path.stem, GridType="Collection",
                             CollectionType="Spatial")
        ET.SubElement(step, "Time", Value=repr(stamp))
        source = os.path.relpath(path, out).replace(os.sep, "/")
        for name in _ordered_sets(sets):
            n, dim, fields = sets[name]
            if n == 0:
                step.append(ET.Comment(f" set {name} is empty "))
                continue
            grid = ET.SubElement(step, "Grid", Name=name, GridType="Uniform")
            topology = ET.SubElement(grid, "Topology", TopologyType="Polyvertex",
                                     NumberOfElements=str(n), NodesPerElement="1")
            topology.append(_first(n, largest, f"{XDMF_SIDECAR}:/iota"))
            if dim == 1:
                geo = ET.SubElement(grid, "Geometry", GeometryType="XYZ")
                geo.append(_item((n, 3), np.dtype("f8"), f"{XDMF_SIDECAR}:/{geometry[path, name]}"))
            else:
                geo = ET.SubElement(grid, "Geometry", GeometryType="XY" if dim == 2 else "XYZ")
                geo.append(_item(fields["x"][0], fields["x"][1], f"{source}:/particles/{name}/x"))
            for field, (shape, dtype) in fields.items():
                if field == "x":
                    continue
                if (dtype.kind, dtype.itemsize) not in _NUMBER_TYPES or len(shape) > 2:
                    grid.append(ET.Comment(f" field {field} ({dtype}, shape {shape}) has no "
                                           "Xdmf attribute type: left out "))
                    continue
                kind = "Scalar" if len(shape) == 1 or shape[1] == 1 else (
                    "Vector" if shape[1] in (2, 3) else "Matrix")
                attribute = ET.SubElement(grid, "Attribute", Name=field, AttributeType=kind,
                                          Center="Node")
                attribute.append(_item(shape, dtype, f"{source}:/particles/{name}/{field}"))
    index = out / XDMF_NAME
    _replace_atomically(index, lambda tmp: _write_xml(tmp, root))
    return [sidecar, index]


def _layout(path):
    """(time, {set: (n, dim, {field: (shape, dtype)})}) of one snapshot, read without data."""
    try:
        with h5py.File(path, "r") as f:
            meta = f.get("meta")
            if not isinstance(meta, h5py.Group) or "schema_version" not in meta.attrs:
                raise ExportError(f"{path} is not a sphmpi snapshot (no /meta with schema_version)")
            stamp = meta.attrs.get("time")
            if stamp is None or np.ndim(stamp) != 0 or np.asarray(stamp).dtype.kind not in "iuf":
                raise ExportError(f"snapshot {path} has no numeric time in /meta")
            particles = f.get("particles")
            if not isinstance(particles, h5py.Group):
                raise ExportError(f"{path} is not a sphmpi snapshot (no /particles group)")
            sets = {}
            for name, group in particles.items():
                fields = {field: (data.shape, data.dtype) for field, data in group.items()
                          if isinstance(data, h5py.Dataset)}
                shape = fields.get("x", ((0,),))[0]
                if len(shape) != 2 or not 1 <= shape[1] <= 3:
                    raise ExportError(f"snapshot {path}: set '{name}' has no positions x of "
                                      "shape (n, 1..3)")
                sets[name] = (shape[0], shape[1], fields)
    except ExportError:
        raise
    except _READ_ERRORS as error:
        raise ExportError(f"cannot read snapshot {path}: {error}") from None
    return float(stamp), sets


def _item(shape, dtype, reference):
    """An HDF DataItem referencing a whole dataset."""
    item = ET.Element("DataItem", Dimensions=" ".join(map(str, shape)), Format="HDF",
                      NumberType=_NUMBER_TYPES[dtype.kind, dtype.itemsize],
                      Precision=str(dtype.itemsize))
    item.text = reference
    return item


def _first(n, total, reference):
    """A HyperSlab DataItem: the first ``n`` values of a 1-D int64 dataset of ``total``."""
    slab = ET.Element("DataItem", ItemType="HyperSlab", Dimensions=str(n), NumberType="Int",
                      Precision="8")
    selection = ET.SubElement(slab, "DataItem", Dimensions="3 1", Format="XML")
    selection.text = f"0 1 {n}"  # start, stride, count
    slab.append(_item((max(total, 1),), np.dtype("i8"), reference))
    return slab
