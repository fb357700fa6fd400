"""Single-rank performance of the WCSPH solver from 1e4 to 1e6 particles.

    python tools/bench.py --out results/bench [--sizes 1e4 1e5 1e6] [--steps 20] [--repeat 3]
                          [--scenes ...] [--front-speed V] [--set KEY=VALUE ...]
                          [--versus KEY=VALUE ...]

For the 2-D dam break and the 3-D dam break, at each particle count (set by dx),
runs ``sphmpi run`` for ``--steps`` steps in a subprocess, ``--repeat`` times,
and keeps the median loop.  From the run card: ns per fluid particle-step (and
particle-steps per second), the mean neighbour count, the time per particle of
a neighbour-list build (``neighbour_search``: cell sort, reordering and list;
the first build, which also loads the compiled code, included), each sweep's
pair evaluations per second (fluid particles x mean neighbours x calls / stage
time) and the peak resident memory per particle, of the whole process and up
to the loop's end (before the final snapshot and checkpoint).
A short run from rest would never rebuild a list with a Verlet skin (the
default): the fluid starts moving along x at ``--front-speed`` (default 3.4 m/s,
the dam break's front speed 2 sqrt(g H); 0: at rest), so the list is rebuilt at
a flowing run's cadence (``builds_in_loop``).  ``--versus KEY=VALUE`` adds a
variant whose runs alternate with the base runs, and reports the median ratio
of their loop times: on a machine whose speed drifts between runs, the ratio is
the figure to trust.  Once per
scene, at the smallest size: the cold start (empty compile caches) and the
cached start (second run), each the wall time to the first step.  Writes
``bench.json``, ``bench.csv`` and, with matplotlib, ``bench.png`` (ns per
particle-step against N, log-log, with the fitted slope).  A tool, not a test:
timings never enter the test suite.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from sphmpi.scene import load_scene  # noqa: E402
from tables import pyplot, write_csv  # noqa: E402

SCENES = {"dam_break_2d": 2, "dam_break_3d": 3}
SWEEPS = ("density", "wall", "forces", "density_gradient")


def fluid_dx(case, n):
    """dx giving about n fluid particles and whole numbers of spacings along every edge
    of the fluid boxes and wall blocks."""
    scene, _ = load_scene(ROOT / "cases" / f"{case}.toml")
    boxes = scene.fluid.boxes
    volume = sum(math.prod(u - lo for lo, u in zip(b.lower, b.upper)) for b in boxes)
    blocks = list(boxes) + list(scene.wall.blocks if scene.wall else ())
    edges = [u - lo for b in blocks for lo, u in zip(b.lower, b.upper)]
    short = min(edges)
    k = max(1, round(short / (volume / n) ** (1.0 / scene.dimension)))
    for step in range(200):   # the nearest k that divides every edge into whole cells
        for candidate in (k + step, k - step):
            dx = short / candidate if candidate > 0 else None
            if dx and all(abs(e / dx - round(e / dx)) < 1e-6 for e in edges):
                return dx
    raise SystemExit(f"{case}: no dx near {short / k:g} divides the fluid boxes")


def run(case, dx, steps, out, env=None, overrides=()):
    """(run card, wall seconds of the whole process, peak RSS bytes of the child);
    ``overrides`` are extra ``--set`` values."""
    argv = [sys.executable, "-c",
            "import resource, sys; from sphmpi.cli import main; status = main(sys.argv[1:]); "
            "print('PEAK_RSS', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss); "
            "sys.exit(status)",
            "run", str(ROOT / "cases" / f"{case}.toml"), "--out", str(out), "--quiet",
            "--max-steps", str(steps), "--set", f"dx={dx!r}", "--set", "output.fields=[]",
            *[arg for value in overrides for arg in ("--set", value)]]
    start = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{case} at dx={dx} failed:\n{done.stderr[-3000:]}")
    peak = int(next(line.split()[1] for line in done.stdout.splitlines()
                    if line.startswith("PEAK_RSS"))) * 1024
    return json.loads((out / "run.json").read_text()), wall, peak


def measure(case, n, steps, repeat, work, variants):
    """One row per variant (a list of overrides each), their runs alternating so that
    a drift of the machine's speed hits every variant alike; a variant's row after
    the first also holds the median over the repeats of its loop time over the
    first variant's (``versus_ratio``)."""
    dx = fluid_dx(case, n)
    results = [[] for _ in variants]
    for k in range(repeat):
        for v, overrides in enumerate(variants):
            results[v].append(run(case, dx, steps, work / f"{case}-{n}-{v}-{k}",
                                  overrides=overrides))
    rows = [row_of(case, dx, r) for r in results]
    for row, r in zip(rows[1:], results[1:]):
        row["versus_ratio"] = float(np.median([a[0]["loop_time_s"] / b[0]["loop_time_s"]
                                               for a, b in zip(r, results[0])]))
    return rows


def row_of(case, dx, results):
    """The figures of the median run of ``results`` (card, wall, peak RSS per run)."""
    card, wall, peak = sorted(results, key=lambda r: r[0]["loop_time_s"])[len(results) // 2]
    fluid = card["n_particles"]["fluid"]
    total = sum(card["n_particles"].values())
    phases = {k: v["max"] for k, v in card["phases"].items()}
    loop, taken = card["loop_time_s"], card["steps_this_run"]
    neighbours = card["mean_neighbours"]
    calls = card["phase_calls"]
    builds = calls["neighbour_search"]                   # the first evaluation's included
    per_build = phases["neighbour_search"] / builds
    row = {"case": case, "dx": dx, "fluid": fluid, "particles": total, "steps": taken,
           "loop_s": loop, "ns_per_particle_step": 1e9 * loop / (fluid * taken),
           "particle_steps_per_s": fluid * taken / loop, "mean_neighbours": neighbours,
           "builds_in_loop": builds - 1,
           "neighbour_search_ns_per_particle": 1e9 * per_build / total,
           "peak_rss_bytes": peak, "peak_bytes_per_particle": peak / total,
           "loop_peak_bytes_per_particle": card["peak_rss_bytes"]["to_loop_end"] / total,
           "loop_times_s": [r[0]["loop_time_s"] for r in results]}
    for sweep in SWEEPS:
        if sweep in phases and phases[sweep] > 0:
            targets = total - fluid if sweep == "wall" else fluid
            row[f"{sweep}_pairs_per_s"] = targets * neighbours * calls[sweep] / phases[sweep]
    return row


def starts(case, n, work, overrides=()):
    """(cold, cached) wall seconds to the first step, at n particles."""
    dx = fluid_dx(case, n)
    with tempfile.TemporaryDirectory() as empty:
        env = {**os.environ, "SPHMPI_CACHE_DIR": f"{empty}/codegen",
               "NUMBA_CACHE_DIR": f"{empty}/numba"}
        times = []
        for k in range(2):
            card, wall, _ = run(case, dx, 1, work / f"{case}-start-{k}", env=env,
                                overrides=overrides)
            times.append(wall - card["loop_time_s"])
    return times


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=float, nargs="+", default=[1e4, 1e5, 1e6])
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "bench")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="scene override for every run, e.g. "
                        "integrator.density=end (repeatable)")
    parser.add_argument("--front-speed", type=float, default=3.4, metavar="V",
                        help="the fluid's initial speed along x, m/s (0: at rest)")
    parser.add_argument("--versus", action="append", default=[], metavar="KEY=VALUE",
                        help="also run with this override, a variant of its own (repeatable), "
                        "alternating with the base runs, and report the loop-time ratio")
    args = parser.parse_args(argv)
    variants = [args.overrides] + [args.overrides + [v] for v in args.versus]
    moving = {case: [] if not args.front_speed else
              ["fluid.initial=uniform", f"fluid.velocity={[args.front_speed] + [0.0] * (dim - 1)}"]
              for case, dim in SCENES.items()}
    labels = ["base"] + args.versus
    args.out.mkdir(parents=True, exist_ok=True)
    rows, start_times = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for case in args.scenes:
            cold, cached = starts(case, int(args.sizes[0]), work, moving[case] + args.overrides)
            start_times[case] = {"cold_s": cold, "cached_s": cached}
            print(f"{case}: cold start {cold:.1f} s, cached start {cached:.2f} s", flush=True)
            for n in args.sizes:
                for label, row in zip(labels, measure(case, int(n), args.steps, args.repeat, work,
                                                      [moving[case] + v for v in variants])):
                    row["variant"] = label
                    rows.append(row)
                    ratio = f"  x{row['versus_ratio']:.3f} base" if "versus_ratio" in row else ""
                    print(f"{case} [{label}]: {row['fluid']:>9} fluid  "
                          f"{row['ns_per_particle_step']:7.0f} "
                          f"ns/particle-step{ratio}  {row['mean_neighbours']:5.1f} neighbours  "
                          f"{row['builds_in_loop']} builds  search "
                          f"{row['neighbour_search_ns_per_particle']:5.1f} ns/particle/build  "
                          f"peak {row['peak_bytes_per_particle']:6.0f} B/particle "
                          f"({row['loop_peak_bytes_per_particle']:.0f} to the loop's end)",
                          flush=True)
    slopes = {}
    series = [(case, label) for case in args.scenes for label in labels]
    for case, label in series:
        mine = [r for r in rows if r["case"] == case and r["variant"] == label]
        if len(mine) > 1:
            name = case if label == "base" else f"{case} [{label}]"
            n = np.log([r["fluid"] for r in mine])
            cost = np.log([r["loop_s"] / r["steps"] for r in mine])
            slopes[name] = float(np.polyfit(n, cost, 1)[0])
            print(f"{name}: cost per step ~ N^{slopes[name]:.3f}")
    (args.out / "bench.json").write_text(json.dumps(
        {"rows": rows, "starts": start_times, "slopes": slopes}, indent=2))
    columns = dict.fromkeys(k for r in rows for k in r if k != "loop_times_s")
    write_csv(args.out / "bench.csv", rows, list(columns))
    plt = pyplot()
    if plt is None:
        return
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for case, label in series:
        mine = [r for r in rows if r["case"] == case and r["variant"] == label]
        name = case if label == "base" else f"{case} [{label}]"
        ax.loglog([r["fluid"] for r in mine], [r["ns_per_particle_step"] for r in mine], "o-",
                  label=name + (f" (slope {slopes[name]:.2f})" if name in slopes else ""))
    ax.set_xlabel("fluid particles")
    ax.set_ylabel("ns per particle-step (1 rank, 1 thread)")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / "bench.png", dpi=120)


if __name__ == "__main__":
    main()
