"""Interpolation study: error against h and against run time, per kernel and form.

For f = sin(2 pi x) sin(2 pi y) on the periodic unit square, every kernel
evaluates the field, its gradient and its Laplacian in every form of
:mod:`sphmpi.interpolation` on three kinds of particle set:

* ``regular``: a square lattice, h = hdx * dx (the particle approximation);
* ``perturbed``: the same lattice with each particle moved by up to 10 % of dx;
* ``continuous``: dx = h / 8, so the sum is the continuous integral to high
  accuracy and the error is the kernel's smoothing error alone (field only).

Errors are relative to the amplitude of the exact quantity (2 pi for the
gradient, 8 pi^2 for the Laplacian).  Time is the median wall time of the
sweep plus the cell-list build, one core.  Writes ``errors.csv`` (one row per
kernel, set, quantity, form, resolution), ``orders.csv`` (observed orders
between successive resolutions) and ``interpolation_study.png``.

    python tools/interpolation_study.py --out results/interpolation
"""
from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np

from sphmpi import kernels
from sphmpi.diagnostics.norms import error_norms
from sphmpi.interpolation import FIELD_FORMS, GRADIENT_FORMS, LAPLACIAN_FORMS, Cloud

K = 2.0 * np.pi
QUANTITIES = {"field": FIELD_FORMS, "gradient": GRADIENT_FORMS, "laplacian": LAPLACIAN_FORMS}
SCALES = {"field": 1.0, "gradient": K, "laplacian": 2.0 * K * K}


def exact(x):
    s, c = np.sin(K * x), np.cos(K * x)
    f = s[:, 0] * s[:, 1]
    grad = K * np.stack([c[:, 0] * s[:, 1], s[:, 0] * c[:, 1]], axis=1)
    return {"field": f, "gradient": grad, "laplacian": -2.0 * K * K * f}


def particles(kind, n, hdx, seed=0):
    """Positions, dx and h of one particle set (see the module docstring)."""
    if kind == "continuous":
        h = hdx / n  # n counts smoothing lengths per unit length here
        n = int(round(8.0 / h))
    dx = 1.0 / n
    g = (np.arange(n) + 0.5) * dx
    x = np.stack([a.ravel() for a in np.meshgrid(g, g, indexing="ij")], axis=1)
    if kind == "perturbed":
        x = np.mod(x + np.random.default_rng(seed).uniform(-0.1, 0.1, x.shape) * dx, 1.0)
    h = hdx * dx if kind != "continuous" else h
    return x, dx, h


def timed(fn, repeat):
    fn()  # compile or load from cache
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times)


def applicable(kernel, quantity, form, kind):
    if not kernel.finite_at_origin and quantity == "field":
        return False
    if kind == "continuous":
        return quantity == "field" and form == "standard"
    return not (quantity == "laplacian" and form == "standard" and not kernel.smooth_at_origin)


def run(kernel_names, kinds, resolutions, hdx, repeat):
    rows = []
    for name in kernel_names:
        kernel = kernels.get(name, 2)
        for kind in kinds:
            for n in resolutions:
                x, dx, h = particles(kind, n, hdx)
                cloud, t_build = timed(lambda: Cloud(x, dx * dx, 1.0, h, name, lower=(0, 0),
                                                     upper=(1, 1), periodic=(0, 1)), repeat)
                truth = exact(x)
                for quantity, forms in QUANTITIES.items():
                    for form in forms:
                        if not applicable(kernel, quantity, form, kind):
                            continue
                        method = getattr(cloud, quantity)
                        value, t_sweep = timed(lambda: method(truth["field"], form=form), repeat)
                        e = error_norms(value, truth[quantity], scale=SCALES[quantity])
                        rows.append({"kernel": name, "set": kind, "quantity": quantity,
                                     "form": form, "n": n, "particles": len(x), "h": h,
                                     "L1": e["L1"], "L2": e["L2"], "Linf": e["Linf"],
                                     "time_s": t_build + t_sweep, "sweep_s": t_sweep})
                print(f"  {name:<15} {kind:<10} n={n:<4} ({len(x)} particles) done",
                      file=sys.stderr)
    return rows


def orders(rows):
    """Observed order between successive resolutions of each series (from L1)."""
    series = {}
    for r in rows:
        series.setdefault((r["kernel"], r["set"], r["quantity"], r["form"]), []).append(r)
    out = []
    for key, rs in series.items():
        rs.sort(key=lambda r: -r["h"])
        for a, b in zip(rs, rs[1:]):
            out.append(dict(zip(("kernel", "set", "quantity", "form"), key),
                            h_coarse=a["h"], h_fine=b["h"],
                            order=float(np.log(a["L1"] / b["L1"]) / np.log(a["h"] / b["h"]))))
    return out


def write_csv(path, rows):
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = sorted({r["set"] for r in rows}, key=["regular", "perturbed", "continuous"].index)
    quantities = [q for q in QUANTITIES if any(r["quantity"] == q for r in rows)]
    names = sorted({r["kernel"] for r in rows})
    colours = dict(zip(names, plt.cm.tab10.colors))
    styles = dict(zip(["standard", "shepard", "difference", "corrected", "morris"],
                      ["-", "--", ":", "--", "--"]))
    fig, axes = plt.subplots(len(quantities), 2 * len(kinds), squeeze=False,
                             figsize=(4.2 * 2 * len(kinds), 3.4 * len(quantities)))
    for qi, quantity in enumerate(quantities):
        for ki, kind in enumerate(kinds):
            for col, xkey, xlabel in ((2 * ki, "h", "h"), (2 * ki + 1, "time_s", "wall time [s]")):
                ax = axes[qi, col]
                for name in names:
                    for form in QUANTITIES[quantity]:
                        rs = sorted((r for r in rows if (r["kernel"], r["set"], r["quantity"],
                                                         r["form"]) == (name, kind, quantity, form)),
                                    key=lambda r: r["h"])
                        if rs:
                            ax.loglog([r[xkey] for r in rs], [r["L1"] for r in rs],
                                      styles[form], marker="o", ms=3, color=colours[name],
                                      label=f"{name} {form}")
                ax.set_xlabel(xlabel)
                ax.set_ylabel(f"L1 error of the {quantity} (relative)")
                ax.set_title(f"{quantity}, {kind}", fontsize=9)
                ax.grid(True, which="both", alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=6, fontsize=7)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("results/interpolation"))
    p.add_argument("--kernels", nargs="+", default=[k for k in kernels.names()])
    p.add_argument("--resolutions", type=int, nargs="+", default=[16, 32, 64, 128],
                   help="particles per unit length (continuous set: smoothing lengths)")
    p.add_argument("--sets", nargs="+", default=["regular", "perturbed", "continuous"],
                   choices=["regular", "perturbed", "continuous"])
    p.add_argument("--hdx", type=float, default=1.3, help="h / dx on the particle sets")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--quick", action="store_true",
                   help="two kernels, n = 16 and 32, one repeat (for tests)")
    args = p.parse_args(argv)
    for name in args.kernels:
        kernels.get(name, 2)  # unknown names fail before any work
    if args.quick:
        args.kernels, args.resolutions, args.repeat = ["cubic_spline", "wendland_c2"], [16, 32], 1
    numba.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = run(args.kernels, args.sets, args.resolutions, args.hdx, args.repeat)
    write_csv(args.out / "errors.csv", rows)
    order_rows = orders(rows)
    write_csv(args.out / "orders.csv", order_rows)
    plot(rows, args.out / "interpolation_study.png")
    finest = {}
    for o in order_rows:
        finest[(o["kernel"], o["set"], o["quantity"], o["form"])] = o["order"]
    print(f"{'kernel':<15} {'set':<10} {'quantity':<9} {'form':<10} {'order (finest pair)':>19}")
    for (name, kind, quantity, form), order in finest.items():
        print(f"{name:<15} {kind:<10} {quantity:<9} {form:<10} {order:19.2f}")
    print(f"wrote {args.out / 'errors.csv'}, {args.out / 'orders.csv'}, "
          f"{args.out / 'interpolation_study.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
