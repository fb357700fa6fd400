"""Particle output: HDF5 snapshots, checkpoints and the export for ParaView.

Submodules: ``snapshot`` (the file layout, the serial writer and the reader),
``writers`` (the writers of a distributed run: collective MPI-IO, a file per
rank joined by virtual datasets, or through rank 0), ``checkpoint`` (restartable
state, two generations) and ``export`` (VTU series and an XDMF index).  Every
writer produces the layout of :mod:`sphmpi.io.snapshot`, so a reader never
cares how a file was written.
"""
from sphmpi.io.snapshot import list_snapshots, read_snapshot, write_snapshot

__all__ = ["list_snapshots", "read_snapshot", "write_snapshot"]
