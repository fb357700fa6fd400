"""Particle output: HDF5 snapshots (later also checkpoints and VTK export).

Submodules: ``snapshot`` (serial snapshot writer and reader, file naming).
The file layout is described in :mod:`sphmpi.io.snapshot`; every writer,
serial or parallel, produces that same layout.
"""
from sphmpi.io.snapshot import read_snapshot, write_snapshot

__all__ = ["read_snapshot", "write_snapshot"]
