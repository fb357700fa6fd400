"""Build ``mpiexec`` command lines that work with MPICH and Open MPI alike.

MPICH (the PyPI ``mpich`` runtime) needs no flags to run as root or with more
ranks than cores, and refuses Open MPI's; Open MPI refuses both without
``--allow-run-as-root`` and ``--oversubscribe``.  Tests, tools and batch scripts
call :func:`mpiexec_command` instead of spelling the flags themselves.
"""
from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys
from pathlib import Path

__all__ = ["find_mpiexec", "mpi_flavour", "mpiexec_command"]


def find_mpiexec():
    """The mpiexec beside this Python (a virtual environment's), else the one on PATH."""
    local = Path(sys.executable).parent / "mpiexec"
    if local.exists():
        return str(local)
    found = shutil.which("mpiexec") or shutil.which("mpirun")
    if found is None:
        raise FileNotFoundError("no mpiexec found: install the 'mpich' extra "
                                "(pip install 'sphmpi[mpich]') or load the site's MPI module")
    return found


@functools.lru_cache(maxsize=None)
def mpi_flavour(mpiexec):
    """'openmpi', 'mpich' or 'unknown', from ``mpiexec --version``."""
    try:
        text = subprocess.run([mpiexec, "--version"], capture_output=True, text=True,
                              timeout=30).stdout + ""
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    if "Open MPI" in text or "OpenRTE" in text:
        return "openmpi"
    if "HYDRA" in text or "MPICH" in text:
        return "mpich"
    return "unknown"


def mpiexec_command(n, argv, *, mpiexec=None):
    """``[mpiexec, flags..., -n, n, *argv]`` for ``n`` ranks on this machine."""
    mpiexec = mpiexec or find_mpiexec()
    flags = []
    if mpi_flavour(mpiexec) == "openmpi":
        if os.geteuid() == 0:
            flags.append("--allow-run-as-root")
        if n > (os.cpu_count() or 1):
            flags.append("--oversubscribe")
    return [mpiexec, *flags, "-n", str(n), *map(str, argv)]
