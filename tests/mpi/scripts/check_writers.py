"""Run under mpiexec: every writer round-trips exactly, an empty rank included.

Usage: check_writers.py OUT_DIR WRITER [WRITER ...].  Each rank holds a share
of the same random particle sets (rank 1 holds no fluid at all, and the last
rank no wall); each writer writes them and rank 0 reads the file back with
``read_snapshot`` and compares, sorted by id, bit for bit.  Prints
``ok <writer> <seconds>`` per writer; a failure raises, which aborts the job.
"""
import os
import sys
import time
from pathlib import Path

import numpy as np

from sphmpi.io import read_snapshot
from sphmpi.io.writers import make_writer
from sphmpi.parallel.comm import install_abort_on_error, world


def full_sets(n_fluid=5000, n_wall=700, dim=2):
    rng = np.random.default_rng(11)
    out = {}
    for name, n, first in (("fluid", n_fluid, 0), ("wall", n_wall, n_fluid)):
        out[name] = {"id": rng.permutation(np.arange(first, first + n)).astype(np.int64),
                     "x": rng.random((n, dim)), "v": rng.normal(size=(n, dim)),
                     "rho": 1000.0 + rng.normal(size=n), "kind": np.full(n, name == "wall",
                                                                         dtype=np.int8)}
    return out


def share(sets, rank, size):
    """This rank's rows: particle k goes to rank k % size, except that rank 1 owns no
    fluid and the last rank no wall (their rows go to rank 0)."""
    mine = {}
    for name, fields in sets.items():
        owner = np.arange(len(fields["id"])) % size
        empty = 1 if name == "fluid" else size - 1
        if size > 1:
            owner[owner == empty] = 0
        mine[name] = {f: a[owner == rank] for f, a in fields.items()}
    return mine


def main():
    out, writers = Path(sys.argv[1]), sys.argv[2:]
    comm = world()
    install_abort_on_error(comm)
    sets = full_sets()
    mine = share(sets, comm.rank, comm.size)
    meta = {"time": 0.25, "step": 7, "scene": {"name": "check"}, "units": {"x": "m"}}
    for choice in writers:
        writer = make_writer(comm, choice)
        path = out / f"snapshot_{writers.index(choice):06d}.h5"
        comm.barrier()
        start = time.perf_counter()
        writer.write(path, mine, meta)
        seconds = time.perf_counter() - start
        if comm.rank == 0:
            back = read_snapshot(path, sort_by_id=True)
            assert back.meta["step"] == 7 and back.meta["scene"] == {"name": "check"}
            for name, fields in sets.items():
                order = np.argsort(fields["id"])
                for field, values in fields.items():
                    got = back.sets[name][field]
                    assert got.dtype == values.dtype, (choice, name, field, got.dtype)
                    assert np.array_equal(got, values[order]), (choice, name, field)
            os.write(1, f"ok {writer.name} {seconds:.3f}\n".encode())
        comm.barrier()


if __name__ == "__main__":
    main()
