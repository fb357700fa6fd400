"""Write and read throughput of the snapshot writers, and of the VTK export.

    python tools/io_benchmark.py --particles 1000000 --ranks 2 [--out DIR]

Launches itself under ``mpiexec`` (the project's launcher helper) with
``--ranks`` ranks; every rank holds an equal share of a 2-D particle set of the
usual output fields (id, x, v, rho, p: 56 bytes per particle) and each writer
available here writes it (gather, rank_files, and mpio when h5py has MPI).  Then
rank 0 reads each file back whole (``read_snapshot``).  Reports MB/s and seconds
(median of ``--repeat``), and, for the last file, the time and peak memory of
``sphmpi export`` to VTU (in a child process, peak RSS from ``getrusage``).
Writes ``io_benchmark.json`` to ``--out``.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def particles(n, rank, size):
    rng = np.random.default_rng(rank)
    lo, hi = n * rank // size, n * (rank + 1) // size
    k = hi - lo
    return {"fluid": {"id": np.arange(lo, hi, dtype=np.int64), "x": rng.random((k, 2)),
                      "v": rng.normal(size=(k, 2)), "rho": 1000.0 + rng.normal(size=k),
                      "p": rng.normal(size=k)}}


def ranks_main(args):
    import h5py

    from sphmpi.io import read_snapshot
    from sphmpi.io.writers import make_writer
    from sphmpi.parallel.comm import world

    comm = world()
    sets = particles(args.particles, comm.rank, comm.size)
    nbytes = comm.sum(float(sum(a.nbytes for f in sets.values() for a in f.values())))
    writers = ["gather", "rank_files"] + (["mpio"] if h5py.get_config().mpi else [])
    out = Path(args.out)
    results = {}
    for number, name in enumerate(writers):
        writer = make_writer(comm, name)
        write_s, read_s = [], []
        for k in range(args.repeat):
            path = out / "snapshots" / f"snapshot_{number * args.repeat + k:06d}.h5"
            comm.barrier()
            start = time.perf_counter()
            writer.write(path, sets, {"time": 0.0, "step": 0})
            comm.barrier()
            write_s.append(time.perf_counter() - start)
            if comm.rank == 0:
                start = time.perf_counter()
                read_snapshot(path)
                read_s.append(time.perf_counter() - start)
        if comm.rank == 0:
            w, r = statistics.median(write_s), statistics.median(read_s)
            results[name] = {"write_s": w, "write_MB_s": nbytes / w / 1e6,
                             "read_s": r, "read_MB_s": nbytes / r / 1e6}
            print(f"{name:>10}: write {w:6.2f} s ({nbytes / w / 1e6:7.0f} MB/s), read "
                  f"{r:6.2f} s ({nbytes / r / 1e6:7.0f} MB/s)", flush=True)
    if comm.rank == 0:
        (out / "writers.json").write_text(json.dumps({"bytes": nbytes, "ranks": comm.size,
                                                      "writers": results}, indent=2))


def export_child(run_dir):
    from sphmpi.io.export import export_run

    start = time.perf_counter()
    export_run(run_dir, fmt="vtu")
    seconds = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    print(json.dumps({"export_s": seconds, "peak_rss_bytes": peak}))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--particles", type=int, default=1_000_000)
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "io_benchmark")
    parser.add_argument("--as-ranks", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--export-child", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.as_ranks:
        return ranks_main(args)
    if args.export_child:
        return export_child(args.export_child)
    from sphmpi.parallel.launch import mpiexec_command

    out = args.out
    (out / "snapshots").mkdir(parents=True, exist_ok=True)
    for old in (out / "snapshots").iterdir():
        subprocess.run(["rm", "-rf", str(old)], check=True)
    subprocess.run(mpiexec_command(args.ranks, [sys.executable, __file__, "--as-ranks",
                                                "--particles", str(args.particles),
                                                "--repeat", str(args.repeat), "--out",
                                                str(out)]), check=True)
    report = json.loads((out / "writers.json").read_text())
    # Export the last snapshot only: one file of `particles` points.
    single = out / "export_run"
    (single / "snapshots").mkdir(parents=True, exist_ok=True)
    last = sorted((out / "snapshots").glob("snapshot_*.h5"))[-1]
    target = single / "snapshots" / "snapshot_000000.h5"
    if target.exists() or target.is_symlink():
        target.unlink()
    from sphmpi.io import read_snapshot, write_snapshot
    s = read_snapshot(last)
    write_snapshot(target, s.sets, meta={"time": 0.0, "step": 0})
    child = subprocess.run([sys.executable, __file__, "--export-child", str(single)],
                           capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    report["export"] = json.loads(child.stdout.strip().splitlines()[-1])
    e = report["export"]
    print(f"    export: {e['export_s']:.2f} s, peak memory {e['peak_rss_bytes'] / 1e6:.0f} MB "
          f"for {args.particles} particles")
    (out / "io_benchmark.json").write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
