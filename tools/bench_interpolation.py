"""Throughput of the interpolation core: pair evaluations per second and memory per particle.

Field + gradient of a scalar on a 2-D lattice of N particles (h = 1.3 dx by default)
on one core, for each cell reach (cells of edge radius / reach).  Prints a table and
writes JSON.  Timings are the median of ``--repeat`` runs after one warm-up.

    python tools/bench_interpolation.py --n 1000000 --out results/bench_interpolation.json
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
import tracemalloc
from pathlib import Path

import numba
import numpy as np

from sphmpi.cells import count_pairs
from sphmpi.interpolation import Cloud


def lattice(n_side, dim):
    dx = 1.0 / n_side
    axes = [(np.arange(n_side) + 0.5) * dx] * dim
    x = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
    return x, dx


def median_time(fn, repeat):
    fn()  # warm-up: compilation or cache load, page faults
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench(n, dim, kernel, hdx, reach, repeat):
    n_side = int(round(n ** (1.0 / dim)))
    x, dx = lattice(n_side, dim)
    n = len(x)
    f = np.sin(2 * np.pi * x[:, 0])
    h = hdx * dx
    lower, upper = np.zeros(dim), np.ones(dim)

    def build():
        return Cloud(x, dx ** dim, 1.0, h, kernel, lower=lower, upper=upper, reach=reach)

    cloud = build()
    pairs = count_pairs(cloud.cells, x, cloud.radius)
    t_build = median_time(build, repeat)
    t_field = median_time(lambda: cloud.field(f), repeat)
    t_grad = median_time(lambda: cloud.gradient(f), repeat)

    tracemalloc.start()
    c = build()
    c.field(f)
    c.gradient(f)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {
        "n": n, "dim": dim, "kernel": kernel, "h_over_dx": hdx, "reach": reach,
        "neighbours_mean": pairs / n,
        "build_s": t_build, "field_s": t_field, "gradient_s": t_grad,
        "field_pairs_per_s": pairs / t_field, "gradient_pairs_per_s": pairs / t_grad,
        "field_gradient_pairs_per_s": 2 * pairs / (t_field + t_grad),
        "ns_per_particle_field_gradient": (t_field + t_grad) / n * 1e9,
        # Inputs, cell list, sorted copies and outputs of one field + gradient call.
        "peak_bytes_per_particle": peak / n,
    }


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=1_000_000, help="particles (rounded to a lattice)")
    p.add_argument("--dim", type=int, default=2, choices=(1, 2, 3))
    p.add_argument("--kernel", default="cubic_spline")
    p.add_argument("--hdx", type=float, default=1.3, help="h / dx")
    p.add_argument("--reach", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--out", type=Path, default=Path("results/bench_interpolation.json"))
    args = p.parse_args(argv)
    numba.set_num_threads(1)
    rows = [bench(args.n, args.dim, args.kernel, args.hdx, r, args.repeat) for r in args.reach]
    print(f"{'reach':>5} {'nbrs':>6} {'build ms':>9} {'field ms':>9} {'grad ms':>8} "
          f"{'Mpairs/s field+grad':>20} {'ns/particle':>12} {'B/particle':>11}")
    for r in rows:
        print(f"{r['reach']:>5} {r['neighbours_mean']:6.1f} {r['build_s'] * 1e3:9.1f} "
              f"{r['field_s'] * 1e3:9.1f} {r['gradient_s'] * 1e3:8.1f} "
              f"{r['field_gradient_pairs_per_s'] / 1e6:20.1f} "
              f"{r['ns_per_particle_field_gradient']:12.1f} {r['peak_bytes_per_particle']:11.0f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    meta = {"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "numba": numba.__version__, "numpy": np.__version__}
    args.out.write_text(json.dumps({"meta": meta, "results": rows}, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
