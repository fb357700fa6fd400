"""Kick-drift-kick leapfrog (velocity Verlet), symplectic and second order.

v^{n+1/2} = v^n + dt/2 a^n, rho likewise; x^{n+1} = x^n + dt v^{n+1/2};
rates at (x^{n+1}, v^{n+1/2}, rho^{n+1/2}); v^{n+1} = v^{n+1/2} + dt/2 a^{n+1}.
(Monaghan 2005, Rep. Prog. Phys. 68, 1703, section 8; velocity-dependent forces
are evaluated with the half-step velocity.)
"""
from __future__ import annotations

from .updates import axpy


def step(state, rates, dt, wrap):
    """Advance ``state`` (a :class:`~sphmpi.driver.State`) by dt; rates() refreshes a."""
    p, idx = state.particles, state.fluid
    axpy(idx, p["v"], 1.0, p["a"], 0.5 * dt)
    if "drho" in state.evolved_rates:
        axpy(idx, p["rho"], 1.0, p["drho"], 0.5 * dt)
    axpy(idx, p["x"], 1.0, p["v"], dt)
    wrap()
    rates()
    idx = state.fluid  # rates() may reorder the particles
    axpy(idx, p["v"], 1.0, p["a"], 0.5 * dt)
    if "drho" in state.evolved_rates:
        axpy(idx, p["rho"], 1.0, p["drho"], 0.5 * dt)
