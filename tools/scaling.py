"""Strong and weak scaling of a scene over MPI ranks, from the runs' own run cards.

    python tools/scaling.py --case dam_break_2d --dx 0.00046 --ranks 1 2 --steps 40
    python tools/scaling.py --case dam_break_2d --dx 0.00092 --ranks 1 2 --weak

Each rank count runs ``sphmpi run`` under ``mpiexec`` (the project's launcher
helper) for a fixed number of steps.  Strong scaling keeps the scene; weak
scaling divides dx by R^(1/dim), so the particles per rank stay about constant.
From each run card: the time-loop wall time, the per-phase times over ranks
(min/mean/max), the halo fraction (halo copies / owned particles) and the share
of the loop spent exchanging halos (the ``halo`` phase: migration, halo build
and refreshes, max over ranks).  Efficiency is T_1 / (R T_R) for strong and
T_1 / T_R for weak scaling, on the loop time.  Writes ``scaling.json``,
``scaling.csv`` and, with matplotlib, ``scaling.png`` to ``--out``.  Repeats
each run ``--repeat`` times and keeps the median loop time.
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from sphmpi.parallel.launch import mpiexec_command  # noqa: E402
from sphmpi.scene import load_scene  # noqa: E402


def run_once(case, ranks, dx, steps, out, extra):
    argv = [sys.executable, "-m", "sphmpi", "run", str(ROOT / "cases" / f"{case}.toml"),
            "--out", str(out), "--max-steps", str(steps), "--quiet", "--set", f"dx={dx!r}"]
    for item in extra:
        argv += ["--set", item]
    done = subprocess.run(mpiexec_command(ranks, argv), capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"run on {ranks} ranks failed:\n{done.stderr[-3000:]}")
    return json.loads((out / "run.json").read_text())


def measure(case, ranks, dx, steps, out, repeat, extra):
    cards = [run_once(case, ranks, dx, steps, out / f"r{ranks}-{k}", extra)
             for k in range(repeat)]
    card = sorted(cards, key=lambda c: c["loop_time_s"])[len(cards) // 2]  # the median run
    phases = card["phases"]
    loop = card["loop_time_s"]
    n = sum(card["n_particles"].values())
    return {"ranks": ranks, "dx": dx, "particles": n, "fluid": card["n_particles"]["fluid"],
            "steps": card["steps"], "loop_time_s": loop,
            "loop_times_s": [c["loop_time_s"] for c in cards],
            "ns_per_particle_step": 1e9 * loop / (card["n_particles"]["fluid"] * card["steps"]),
            "halo_fraction": card["halo_fraction"],
            "halo_share": phases.get("halo", {}).get("max", 0.0) / loop if loop else 0.0,
            "phases": phases, "load_balance": card["load_balance"]}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--case", default="dam_break_2d")
    parser.add_argument("--dx", type=float, required=True, help="dx of the 1-rank run")
    parser.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--weak", action="store_true", help="weak instead of strong scaling")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="extra scene overrides for every run")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "scaling")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    dim = load_scene(ROOT / "cases" / f"{args.case}.toml")[0].dimension
    rows = []
    for ranks in args.ranks:
        dx = args.dx / ranks ** (1.0 / dim) if args.weak else args.dx
        rows.append(measure(args.case, ranks, dx, args.steps, args.out, args.repeat, args.set))
        base = rows[0]
        speedup = base["loop_time_s"] / rows[-1]["loop_time_s"]
        rows[-1]["efficiency"] = (speedup * base["ranks"] / ranks if not args.weak else
                                  base["loop_time_s"] * (rows[-1]["particles"] / base["particles"])
                                  * base["ranks"] / ranks / rows[-1]["loop_time_s"])
        r = rows[-1]
        print(f"{ranks:>3} ranks  {r['fluid']:>8} fluid  loop {r['loop_time_s']:8.2f} s  "
              f"{r['ns_per_particle_step']:7.0f} ns/particle-step  efficiency "
              f"{100 * r['efficiency']:5.1f} %  halo/owned {r['halo_fraction']:.3f}  "
              f"halo share {100 * r['halo_share']:4.1f} %", flush=True)
    kind = "weak" if args.weak else "strong"
    (args.out / "scaling.json").write_text(json.dumps({"case": args.case, "kind": kind,
                                                       "rows": rows}, indent=2))
    with open(args.out / "scaling.csv", "w", newline="") as f:
        keys = ["ranks", "dx", "particles", "fluid", "steps", "loop_time_s",
                "ns_per_particle_step", "efficiency", "halo_fraction", "halo_share"]
        writer = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot([r["ranks"] for r in rows], [100 * r["efficiency"] for r in rows], "o-")
    ax.set_xlabel("MPI ranks")
    ax.set_ylabel(f"{kind} scaling efficiency (%)")
    ax.set_title(f"{args.case}, {rows[0]['fluid']} fluid particles on 1 rank")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out / "scaling.png", dpi=120)


if __name__ == "__main__":
    main()
