"""Kick-drift-kick leapfrog (velocity Verlet), symplectic in (x, v) and second order.

v^{n+1/2} = v^n + dt/2 a^n; x^{n+1} = x^n + dt v^{n+1/2}; rates at x^{n+1};
v^{n+1} = v^{n+1/2} + dt/2 a^{n+1} (Monaghan 2005, Rep. Prog. Phys. 68, 1703,
section 8; velocity-dependent forces see the half-step velocity).

An evolved density drifts with the positions.  Its rate depends on x and v, so
it is taken at the half-step velocity at both ends of the drift and averaged
(``trapezoid``): rho^{n+1} = rho^n + dt/2 (drho(x^n, v^{n+1/2}) + drho(x^{n+1},
v^{n+1/2})), the second rate being evaluated before the equation of state, so the
pressure at x^{n+1} comes from rho^{n+1}.  With ``trapezoid=False`` only the
second rate is used, rho^{n+1} = rho^n + dt drho(x^{n+1}, v^{n+1/2}): one density
sweep fewer, still centred in v (the acoustic coupling) but first order in the
motion of x over the step.  A density that lags half a step (rho^{n+1/2} with
x^{n+1}) feeds energy into acoustic modes and blows up free-surface flows.

With a transport velocity (Adami, Hu & Adams 2013, section 2.5) the drift uses
v_adv^{n+1/2} = v^{n+1/2} + dt/2 a_bg^n instead of v^{n+1/2}; with XSPH it adds
the smoothing correction of the last rate evaluation.
"""
from __future__ import annotations

from .updates import axpy, copy


def step(state, solver, dt, trapezoid=True):
    """Advance ``state`` (a :class:`~sphmpi.solver.State`) by dt with ``solver``'s rates;
    ``trapezoid``: an evolved density drifts with the mean of its rates before and
    after the drift, else with the rate after it."""
    p, idx = state.particles, state.fluid
    density = "drho" in state.evolved_rates
    axpy(idx, p["v"], 1.0, p["a"], 0.5 * dt)
    if density and trapezoid:
        solver.density_rate(state)          # at x^n, v^{n+1/2}
        copy(idx, p["drho0"], p["drho"])
    drift = p["v"]
    if "v_adv" in p:
        copy(idx, p["v_adv"], p["v"])
        axpy(idx, p["v_adv"], 1.0, p["a_bg"], 0.5 * dt)
        drift = p["v_adv"]
    axpy(idx, p["x"], 1.0, drift, dt)
    if "dv_xsph" in p:
        axpy(idx, p["x"], 1.0, p["dv_xsph"], dt)

    def advance_density():
        i = state.fluid
        if trapezoid:
            axpy(i, p["rho"], 1.0, p["drho0"], 0.5 * dt)
            axpy(i, p["rho"], 1.0, p["drho"], 0.5 * dt)
        else:
            axpy(i, p["rho"], 1.0, p["drho"], dt)

    solver.rates(state, after_density=advance_density if density else None)
    axpy(state.fluid, p["v"], 1.0, p["a"], 0.5 * dt)
