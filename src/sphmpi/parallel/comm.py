"""Communicators: a serial one that never imports mpi4py, and one over MPI.

Reductions on numbers only (no pickle): the MPI one uses mpi4py's buffer
(uppercase) calls on one-element numpy arrays.  :func:`world` decides from the
environment whether an MPI launcher (mpiexec/mpirun of MPICH or Open MPI, srun)
started the process; only then is mpi4py imported.
"""
from __future__ import annotations

import os
import sys
import traceback

import numpy as np

__all__ = ["SerialComm", "MpiComm", "world", "launched_by_mpi", "install_abort_on_error"]

# Variables that MPI launchers set in every rank's environment.
_LAUNCHER_VARIABLES = ("PMI_RANK", "PMI_SIZE", "PMIX_RANK", "OMPI_COMM_WORLD_SIZE",
                       "MPI_LOCALRANKID", "HYDRA_CONTROL_FD")


def launched_by_mpi(environ=os.environ):
    """True when an MPI launcher started this process (even with a single rank)."""
    return any(name in environ for name in _LAUNCHER_VARIABLES)


class SerialComm:
    """One rank; every collective is the identity."""

    rank = 0
    size = 1

    def barrier(self):
        pass

    def min(self, value):
        return value

    def max(self, value):
        return value

    def sum(self, value):
        return value

    def abort(self, code=1):
        os._exit(code)


class MpiComm:
    """A thin wrapper over an mpi4py communicator with buffer-based reductions."""

    def __init__(self, comm):
        from mpi4py import MPI

        self._mpi = MPI
        self.comm = comm
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()

    def barrier(self):
        self.comm.Barrier()

    def _reduce(self, value, op):
        send = np.array([value], dtype=np.float64)
        recv = np.empty(1, dtype=np.float64)
        self.comm.Allreduce(send, recv, op=op)
        return float(recv[0])

    def min(self, value):
        return self._reduce(value, self._mpi.MIN)

    def max(self, value):
        return self._reduce(value, self._mpi.MAX)

    def sum(self, value):
        """A float sum; its last digits depend on the rank count (see STACK notes)."""
        return self._reduce(value, self._mpi.SUM)

    def abort(self, code=1):
        self.comm.Abort(code)


def world():
    """The communicator of this process: MPI when launched by MPI, else serial."""
    if not launched_by_mpi():
        return SerialComm()
    from mpi4py import MPI

    return MpiComm(MPI.COMM_WORLD)


def install_abort_on_error(comm):
    """Make an uncaught exception on any rank abort the whole job at once.

    Without this, one rank's exception leaves the others waiting in a collective
    forever.  The hook prints the traceback prefixed with the rank, then calls
    MPI_Abort; on a single rank it leaves Python's default behaviour.
    """
    if comm.size == 1:
        return

    def hook(kind, value, tb):
        text = "".join(traceback.format_exception(kind, value, tb))
        sys.stderr.write("".join(f"[rank {comm.rank}] {line}\n" for line in text.splitlines()))
        sys.stderr.flush()
        comm.abort(1)

    sys.excepthook = hook
