"""Time integrators over a Plan's evolved fields: ``kdk`` and ``pc``.

An integrator advances the fluid particles by one step through a solver's
``rates(state, after_density=None)`` (neighbour list and every stage) and
``density_rate(state)`` (the density stage alone, on the current list); it never
sees physics, MPI or the periodic wrap (the solver's list build does it).
"""
from __future__ import annotations

from functools import partial

from . import kdk, pc

SCHEMES = {"kdk": kdk.step, "pc": pc.step}


def stepper(plan):
    """The step function ``step(state, solver, dt)`` of ``plan``'s integrator."""
    if plan.scheme == "kdk":
        return partial(kdk.step, trapezoid=plan.density_update == "trapezoid")
    return SCHEMES[plan.scheme]
