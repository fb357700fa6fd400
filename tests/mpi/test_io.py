"""Snapshot writers under mpiexec: each round-trips exactly, a rank with no particles
of a set included.  The MPI-IO writer needs h5py built with MPI: `.ci/run` runs this
file again in the environment `tools/build_parallel_h5py.sh` builds."""
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from sphmpi.io.writers import make_writer
from sphmpi.parallel.comm import SerialComm
from sphmpi.parallel.launch import mpiexec_command

SCRIPT = Path(__file__).parent / "scripts" / "check_writers.py"
HAS_MPI_H5PY = bool(h5py.get_config().mpi)


def check(ranks, writers, tmp_path):
    done = subprocess.run(mpiexec_command(ranks, [sys.executable, str(SCRIPT), str(tmp_path),
                                                  *writers]),
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return [line.split()[1] for line in done.stdout.splitlines() if line.startswith("ok")]


@pytest.mark.parametrize("ranks", [1, 2, 3])
def test_gather_and_rank_file_writers_round_trip(ranks, tmp_path):
    names = check(ranks, ["gather", "rank_files", "auto"], tmp_path)
    auto = "gather" if ranks == 1 else ("mpio" if HAS_MPI_H5PY else "rank_files")
    assert names == ["gather", "rank_files", auto]


@pytest.mark.skipif(not HAS_MPI_H5PY, reason="h5py is a serial build here; .ci/run runs this "
                    "test in the parallel-HDF5 environment of tools/build_parallel_h5py.sh")
@pytest.mark.parametrize("ranks", [2, 3])
def test_mpio_writer_round_trips_with_an_empty_rank(ranks, tmp_path):
    assert check(ranks, ["mpio"], tmp_path) == ["mpio"]


def test_asking_for_mpio_without_parallel_h5py_is_a_clear_error():
    if HAS_MPI_H5PY:
        pytest.skip("h5py has MPI here")
    with pytest.raises(ValueError, match="needs h5py built with MPI"):
        make_writer(SerialComm(), "mpio")
