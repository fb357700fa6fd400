"""The rates of a Plan: cell list, particle order and the generated stages.

:class:`State` is where a run stands; :class:`Solver` evaluates the rates of the
current positions (sorting the particles into cells first), the density stages
alone, the periodic wrap and the time step.  Integrators drive it; it knows no
time loop and no output.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .cells import build_cells, make_grid
from .diagnostics.timers import PhaseTimers
from .fields import FLUID
from .integrators.updates import wrap as wrap_positions
from .timestep import bound, signal_and_force

__all__ = ["State", "Solver"]


@dataclass
class State:
    """The particles and where the loop stands."""

    particles: object
    evolved_rates: tuple
    fluid: np.ndarray = None
    wall: np.ndarray = None
    t: float = 0.0
    step: int = 0
    dt: float = 0.0


@dataclass
class Solver:
    """Rates of a Plan: cell list, particle reordering and the generated stages."""

    plan: object
    scene: object
    module: object
    constants: np.ndarray
    timers: PhaseTimers
    grid: object = None
    cells: object = None
    reach: int = 2
    guard: object = None      # called with the state before the cell list is built
    lower: np.ndarray = field(init=False)
    period: np.ndarray = field(init=False)

    def __post_init__(self):
        d = self.plan.dim
        self.lower = np.asarray(self.scene.domain.lower, float)
        upper = np.asarray(self.scene.domain.upper, float)
        self.period = np.array([upper[a] - self.lower[a] if a in self.plan.periodic else 0.0
                                for a in range(d)])
        self.h = self.scene.kernel.h_over_dx * self.scene.dx
        self.radius = self.plan.support * self.h
        self.upper = upper

    def rates(self, state, after_density=None):
        """Sort into cells (reordering the particles) and run every stage.

        ``after_density`` runs between the density stage and the equation of
        state (the leapfrog advances an evolved density there).  Positions are
        checked first, so a run that blew up fails with a diagnosis instead of
        an oversized cell grid.
        """
        p = state.particles
        if self.guard is not None and state.fluid is not None:
            self.guard(state)
        with self.timers.phase("neighbour_search"):
            self.grid = make_grid(p["x"], self.radius, self.lower, self.upper,
                                  self.plan.periodic, self.reach)
            self.cells = build_cells(p["x"], self.grid, p["id"])
            p.permute(self.cells.order)
            kind = p["kind"]
            state.fluid = np.flatnonzero(kind == FLUID)
            state.wall = np.flatnonzero(kind != FLUID)
        for stage in self.plan.stages:
            self._run_stage(state, stage)
            if stage.slot == "density" and after_density is not None:
                after_density()

    def density_rate(self, state):
        """The density stages alone, on the current cell list and particle order."""
        for stage in self.plan.stages:
            if stage.slot in ("density_gradient", "density"):
                self._run_stage(state, stage)

    def _run_stage(self, state, stage):
        p = state.particles
        arrays = [p[f] for f in self.plan.fields]
        targets = state.fluid if stage.targets == "fluid" else state.wall
        fn = getattr(self.module, stage.slot)
        with self.timers.phase(stage.slot):
            if stage.neighbours is None:
                fn(targets, self.constants, *arrays)
            else:
                fn(targets, p["x"], self.grid, self.cells.cell_start, self.h,
                   self.constants, *arrays)

    def wrap(self, state):
        if self.plan.periodic:
            wrap_positions(state.fluid, state.particles["x"], self.lower, self.period)

    def time_step(self, state, terms):
        if self.scene.time.dt is not None:
            return self.scene.time.dt, "fixed"
        p = state.particles
        cs = p["cs"] if "cs" in p else np.zeros(0)
        signal, accel = signal_and_force(state.fluid, cs, p["v"], p["a"])
        nu = next((t.params.nu for t in terms if t.key == "viscosity.morris1997"), math.inf)
        return bound(self.plan.dt_bounds, h=self.h, time=self.scene.time, signal=signal,
                     accel=accel, nu=nu)
