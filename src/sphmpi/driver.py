"""The time loop: orders the layers, holds no physics.

One step: integrator (kicks, drift, rates = cell list + stages), health check,
time step, output when due, diagnostics.  The run writes its resolved scene,
snapshots and run card into the output folder.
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
from .diagnostics.health import HealthError, Monitor
from .diagnostics.progress import Progress
from .diagnostics.runcard import format_summary, write_run_card
from .diagnostics.timers import PhaseTimers
from .fields import SET_NAMES
from .initial import make_particles
from .integrators import SCHEMES
from .io.snapshot import snapshot_name, write_snapshot
from .plan import constant_values, make_plan
from .solver import Solver, State

__all__ = ["run", "EXIT_HEALTH"]

EXIT_HEALTH = 3  # exit status of a run stopped by the health monitor


def _sets(particles, fields):
    kind = particles["kind"]
    out = {}
    for k, name in enumerate(SET_NAMES):
        sel = np.flatnonzero(kind == k)
        if len(sel):
            out[name] = {f: particles[f][sel] for f in fields if f in particles}
    return out


def _write(out_dir, index, state, plan, scene_dict, compression):
    path = out_dir / "snapshots" / snapshot_name(index)
    write_snapshot(path, _sets(state.particles, plan.output_fields),
                   meta={"time": state.t, "step": state.step, "scene": scene_dict,
                         "plan": plan.to_dict()}, compression="gzip" if compression else None)
    return path


def run(scene, terms, out_dir, *, max_steps=None, quiet=False, scene_dir=Path(".")):
    """Run ``scene`` into ``out_dir``; returns (exit status, run card)."""
    wall_start = clock.perf_counter()
    out_dir = Path(out_dir)
    (out_dir / "snapshots").mkdir(parents=True, exist_ok=True)
    timers = PhaseTimers()
    plan = make_plan(scene, terms)
    scene_dict = config.to_dict(scene)
    (out_dir / "scene.toml").write_text(config.dumps_toml(scene_dict))
    with timers.phase("setup"):
        particles = make_particles(scene, terms, plan, scene_dir=scene_dir)
    with timers.phase("compile"):
        module = compile_plan(plan)
    solver = Solver(plan, scene, module, np.array(constant_values(plan, scene, terms)), timers)
    state = State(particles, tuple(f"d{f}" for f in plan.evolved if f == "rho"))
    with timers.phase("compile"):  # the first evaluation compiles or loads the stages
        solver.rates(state)
    eos = next(t for t in terms if t.family == "eos").params
    monitor = Monitor(scene.health, eos.rho0, solver.lower, solver.upper,
                      np.array([1 if a in plan.periodic else 0 for a in range(plan.dim)]))
    monitor.start(particles, state.fluid)
    # During a step, the state already moved to t + dt (state.dt is the step's dt).
    solver.guard = lambda s: monitor.check_state(s.particles, s.fluid, step=s.step + 1,
                                                 time=s.t + s.dt, dt=s.dt)
    comparison = make_comparison(scene, terms)
    step_fn = SCHEMES[plan.scheme]
    t_end = scene.time.t_end
    interval = scene.output.interval or t_end
    next_output, index = interval, 0
    with timers.phase("output"):
        _write(out_dir, index, state, plan, scene_dict, scene.output.compression)
    conservation0 = _conserved(state)
    status, failure = 0, None
    progress = Progress(t_end, enabled=False if quiet else None)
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
            monitor.check(state.particles, state.fluid, step=state.step, time=state.t, dt=allowed)
            if comparison is not None:
                comparison.observe(state.t, state.particles, state.fluid)
            if state.t >= next_output * (1 - 1e-12) and state.t < t_end * (1 - 1e-12):
                index += 1
                with timers.phase("output"):
                    _write(out_dir, index, state, plan, scene_dict, scene.output.compression)
                next_output += interval
            progress.update(state.t, dt, state.step)
    except HealthError as err:
        status, failure = EXIT_HEALTH, err.report
        if failure["step"] > state.step:  # caught inside the step, before it finished
            state.step, state.t = failure["step"], failure["time"]
        print(f"sphmpi: {err}", file=sys.stderr)
    finally:
        progress.close()
    loop_time = clock.perf_counter() - loop_start
    phases = _phases(timers, before_loop)
    with timers.phase("output"):
        final = _write(out_dir, index + 1, state, plan, scene_dict, scene.output.compression)
    card = _card(scene, plan, state, phases, wall_start, loop_time, conservation0, comparison,
                 failure, final)
    card["dt_limited_by"] = limited_by  # steps per bound that set dt
    write_run_card(out_dir / "run.json", card)
    print(format_summary(card))
    return status, card


def _phases(timers, before_loop):
    """Phase totals with ``step`` (which nests the rates) replaced by ``integration``:
    the integrator's own updates, i.e. the steps' time less the phases inside them."""
    totals = timers.totals()
    step = totals.pop("step", 0.0)
    nested = sum(totals.get(name, 0.0) - before_loop.get(name, 0.0)
                 for name in totals if name not in ("setup", "compile", "output"))
    return {**totals, "integration": max(step - nested, 0.0)}


def _conserved(state):
    p, f = state.particles, state.fluid
    m = p["m"][f]
    return {"mass": float(m.sum()), "momentum": (m[:, None] * p["v"][f]).sum(axis=0).tolist(),
            "kinetic_energy": float(0.5 * np.sum(m * np.sum(p["v"][f] ** 2, axis=1)))}


def _card(scene, plan, state, phases, wall_start, loop_time, conservation0, comparison,
          failure, final):
    import numba

    counts = {name: int(np.sum(state.particles["kind"] == k)) for k, name in enumerate(SET_NAMES)
              if name in plan.sets}
    n_fluid = counts["fluid"]
    wall_time = clock.perf_counter() - wall_start
    now = _conserved(state)
    scale = max(abs(conservation0["mass"]), 1e-300)
    card = {
        "scene": scene.name, "n_particles": counts, "kernel": plan.kernel, "terms": plan.terms,
        "integrator": plan.scheme, "ranks": 1, "threads": numba.get_num_threads(),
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
        card["errors"] = comparison.errors(state.t, state.particles, state.fluid)
    if failure is not None:
        card["failure"] = failure
    return card
