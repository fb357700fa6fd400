"""The time loop: orders the layers, holds no physics.

One step: integrator (kicks, drift, rates = halo + cell list + stages), health
check on every rank (a failure anywhere stops all), time step, rebalancing when
due, output when due, diagnostics.  Rank 0 writes the resolved scene, the
snapshots (gathered in id order) and the run card into the output folder.
"""
from __future__ import annotations

import platform
import sys
import time as clock
from pathlib import Path

import numpy as np

from . import __version__, config
from .codegen.solver import compile_plan
from .comparisons import make_comparison
from .diagnostics.health import HealthError, Monitor, check_on_all_ranks
from .diagnostics.progress import Progress
from .diagnostics.runcard import format_summary, write_run_card
from .diagnostics.timers import PhaseTimers, reduce_phases
from .fields import SET_NAMES
from .initial import make_particles
from .integrators import SCHEMES
from .io.snapshot import snapshot_name, write_snapshot
from .parallel.collect import collect
from .parallel.comm import SerialComm
from .parallel.balance import LoadBalancer
from .parallel.distribution import Distribution
from .plan import constant_values, make_plan
from .solver import Solver, State

__all__ = ["run", "EXIT_HEALTH"]

EXIT_HEALTH = 3  # exit status of a run stopped by the health monitor


def _collect_sets(dist, particles, fields):
    """Set name -> {field: array sorted by id} of every rank's owned particles, on rank 0."""
    kind, owned = particles["kind"], dist.owned_index(particles)
    out = {}
    for k, name in enumerate(SET_NAMES):
        rows = collect(dist.comm, particles, owned[kind[owned] == k],
                       [f for f in fields if f in particles])
        if rows is not None and len(rows["id"]):
            out[name] = rows
    return out


def _write(out_dir, index, state, dist, plan, scene_dict, compression):
    sets = _collect_sets(dist, state.particles, plan.output_fields)
    path = out_dir / "snapshots" / snapshot_name(index)
    if dist.comm.rank == 0:
        write_snapshot(path, sets, meta={"time": state.t, "step": state.step,
                                         "scene": scene_dict, "plan": plan.to_dict()},
                       compression="gzip" if compression else None)
    return path


def _fluid_view(dist, state, fields):
    """(particles, fluid index) of the whole fluid on rank 0, in id order; else (None, None)."""
    rows = collect(dist.comm, state.particles, state.fluid,
                   [f for f in fields if f in state.particles])
    return (rows, np.arange(len(rows["id"]))) if rows is not None else (None, None)


def run(scene, terms, out_dir, *, comm=None, max_steps=None, quiet=False, scene_dir=Path(".")):
    """Run ``scene`` into ``out_dir`` on the ranks of ``comm``; returns (status, run card).

    Every rank returns the same status; the run card is complete on rank 0.
    """
    comm = comm or SerialComm()
    root = comm.rank == 0
    wall_start = clock.perf_counter()
    out_dir = Path(out_dir)
    if root:
        (out_dir / "snapshots").mkdir(parents=True, exist_ok=True)
    timers = PhaseTimers()
    plan = make_plan(scene, terms)
    scene_dict = config.to_dict(scene)
    if root:
        (out_dir / "scene.toml").write_text(config.dumps_toml(scene_dict))
    reach = 2
    with timers.phase("setup"):
        particles = make_particles(scene, terms, plan, scene_dir=scene_dir)
        h = scene.kernel.h_over_dx * scene.dx
        dist = Distribution.start(comm, particles, lower=scene.domain.lower,
                                  upper=scene.domain.upper, periodic=plan.periodic,
                                  radius=plan.support * h, reach=reach)
    with timers.phase("compile"):
        module = compile_plan(plan, threads=scene.parallel.threads)
    solver = Solver(plan, scene, module, np.array(constant_values(plan, scene, terms)), timers,
                    distribution=dist, reach=reach)
    state = State(particles, tuple(f"d{f}" for f in plan.evolved if f == "rho"))
    with timers.phase("compile"):  # the first evaluation compiles or loads the stages
        solver.rates(state)
    eos = next(t for t in terms if t.family == "eos").params
    monitor = Monitor(scene.health, eos.rho0, solver.lower, solver.upper,
                      np.array([1 if a in plan.periodic else 0 for a in range(plan.dim)]))
    total_nbrs, n_fluid = comm.sum_ints([particles["nbrs"][state.fluid].sum(), len(state.fluid)])
    monitor.initial_neighbours = total_nbrs / n_fluid if n_fluid else 0.0
    # During a step, the state already moved to t + dt (state.dt is the step's dt).
    solver.guard = lambda s: check_on_all_ranks(comm, lambda: monitor.check_state(
        s.particles, s.fluid, step=s.step + 1, time=s.t + s.dt, dt=s.dt))
    comparison = make_comparison(scene, terms)
    observed = getattr(comparison, "observes", ())
    balancer = LoadBalancer(dist, timers, scene.parallel)
    balancer.rebalance(state)
    step_fn = SCHEMES[plan.scheme]
    t_end = scene.time.t_end
    interval = scene.output.interval or t_end
    next_output, index = interval, 0
    with timers.phase("output"):
        _write(out_dir, index, state, dist, plan, scene_dict, scene.output.compression)
    conservation0 = _conserved(*_fluid_view(dist, state, ("m", "v")))
    status, failure = 0, None
    progress = Progress(t_end, enabled=False if (quiet or not root) else None)
    limited_by = {}
    loop_start = clock.perf_counter()
    before_loop = timers.totals()
    try:
        while state.t < t_end * (1 - 1e-12) and (max_steps is None or state.step < max_steps):
            allowed, limiter = solver.time_step(state, terms)
            dt = min(allowed, t_end - state.t)  # the last step lands on t_end
            limited_by[limiter] = limited_by.get(limiter, 0) + 1
            state.dt = dt
            with timers.phase("step"):
                step_fn(state, solver, dt)
            state.t += dt
            state.step += 1
            # The monitor judges the bound, not a last step shortened to hit t_end.
            check_on_all_ranks(comm, lambda: monitor.check(
                state.particles, state.fluid, step=state.step, time=state.t, dt=allowed))
            if observed:
                with timers.phase("observe"):
                    view, fluid = _fluid_view(dist, state, observed)
                    if root:
                        comparison.observe(state.t, view, fluid)
            elif hasattr(comparison, "sample"):
                with timers.phase("observe"):
                    maxima = comm.max_array(comparison.sample(state.particles, state.fluid))
                    if root:
                        comparison.observe(state.t, None, None, maxima)
            balancer.after_step(state)
            if state.t >= next_output * (1 - 1e-12) and state.t < t_end * (1 - 1e-12):
                index += 1
                with timers.phase("output"):
                    _write(out_dir, index, state, dist, plan, scene_dict,
                           scene.output.compression)
                next_output += interval
                if comm.size > 1:
                    progress.note = f"imbalance {balancer.output_interval(state):.2f}"
            progress.update(state.t, dt, state.step)
    except HealthError as err:
        status, failure = EXIT_HEALTH, err.report
        if failure["step"] > state.step:  # caught inside the step, before it finished
            state.step, state.t = failure["step"], failure["time"]
        if root:
            print(f"sphmpi: {err}", file=sys.stderr)
    finally:
        progress.close()
    loop_time = clock.perf_counter() - loop_start
    phases = reduce_phases(comm.gather_object(_phases(timers, before_loop)) or [{}])
    with timers.phase("output"):
        final = _write(out_dir, index + 1, state, dist, plan, scene_dict, scene.output.compression)
    view, fluid = _fluid_view(dist, state, ("x", "v", "m", "rho", "p"))
    counts = comm.sum_ints([np.count_nonzero(state.particles["kind"][dist.owned_index(
        state.particles)] == k) for k in range(len(SET_NAMES))])
    halo = comm.sum_ints([dist.halo.n_halo, dist.halo.n_owned])
    card = None
    if root:
        card = _card(scene, plan, state, phases, wall_start, loop_time, conservation0,
                     comparison, failure, final, view, fluid, counts)
        card["dt_limited_by"] = limited_by  # steps per bound that set dt
        card["ranks"] = comm.size
        card["halo_fraction"] = float(halo[0] / halo[1]) if halo[1] else 0.0
        card["load_balance"] = {"threshold": scene.parallel.rebalance_threshold,
                                "rebalances": dist.rebalances, "history": balancer.history,
                                "at_output": balancer.at_output}
        write_run_card(out_dir / "run.json", card)
        print(format_summary(card))
    return status, card


def _phases(timers, before_loop):
    """Phase totals with ``step`` (which nests the rates) replaced by ``integration``:
    the integrator's own updates, i.e. the steps' time less the phases inside them."""
    totals = timers.totals()
    step = totals.pop("step", 0.0)
    nested = sum(totals.get(name, 0.0) - before_loop.get(name, 0.0)
                 for name in totals if name not in ("setup", "compile", "output", "observe"))
    return {**totals, "integration": max(step - nested, 0.0)}


def _conserved(p, f):
    """Mass, momentum and kinetic energy of the fluid (rank 0's view; None elsewhere)."""
    if p is None:
        return None
    m = p["m"][f]
    return {"mass": float(m.sum()), "momentum": (m[:, None] * p["v"][f]).sum(axis=0).tolist(),
            "kinetic_energy": float(0.5 * np.sum(m * np.sum(p["v"][f] ** 2, axis=1)))}


def _card(scene, plan, state, phases, wall_start, loop_time, conservation0, comparison,
          failure, final, view, fluid, counts):
    import numba

    counts = {name: int(counts[k]) for k, name in enumerate(SET_NAMES) if name in plan.sets}
    n_fluid = counts["fluid"]
    wall_time = clock.perf_counter() - wall_start
    now = _conserved(view, fluid)
    scale = max(abs(conservation0["mass"]), 1e-300)
    card = {
        "scene": scene.name, "n_particles": counts, "kernel": plan.kernel, "terms": plan.terms,
        "integrator": plan.scheme, "threads": scene.parallel.threads,
        "versions": {"sphmpi": __version__, "numpy": np.__version__, "numba": numba.__version__,
                     "python": platform.python_version()},
        "steps": state.step, "sim_time": state.t, "wall_time_s": wall_time,
        "loop_time_s": loop_time,
        "particle_steps_per_s": n_fluid * state.step / loop_time if loop_time > 0 else 0.0,
        "sim_per_wall": state.t / loop_time if loop_time > 0 else 0.0,
        "phases": phases,
        "conservation": {"mass_drift": (now["mass"] - conservation0["mass"]) / scale,
                         "momentum": now["momentum"], "kinetic_energy": now["kinetic_energy"],
                         "kinetic_energy_initial": conservation0["kinetic_energy"]},
        "final_snapshot": str(final),
    }
    if comparison is not None and failure is None:
        card["errors"] = comparison.errors(state.t, view, fluid)
    if failure is not None:
        card["failure"] = failure
    return card
