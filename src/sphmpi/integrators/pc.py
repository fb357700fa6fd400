"""Predictor-corrector (Monaghan 1989, J. Comput. Phys. 82, 1, eq. 4.1-4.3).

Predict to the half step with the last rates, evaluate the rates there, correct
the half step with them and extrapolate: y^{n+1} = 2 y^{n+1/2} - y^n for
y = x, v, rho.  One rate evaluation per step; second order.
"""
from __future__ import annotations

from .updates import axpy, copy


def step(state, solver, dt):
    """Advance ``state`` by dt with ``solver``'s rates at the predicted state."""
    p, idx = state.particles, state.fluid
    evolved = [("v", "a"), ("x", "v")] + [("rho", "drho")] * ("drho" in state.evolved_rates)
    for field, _ in evolved:
        copy(idx, p[field + "0"], p[field])
    # predictor: y* = y^n + dt/2 rate^n (x with v^n)
    for field, rate in evolved:
        axpy(idx, p[field], 1.0, p[rate + "0"] if field == "x" else p[rate], 0.5 * dt)
    if "dv_xsph" in p:  # XSPH: the drift adds the smoothing correction
        axpy(idx, p["x"], 1.0, p["dv_xsph"], 0.5 * dt)
    solver.wrap(state)
    solver.rates(state)
    idx = state.fluid
    # corrector: y^{n+1/2} = y^n + dt/2 rate^{n+1/2}; x uses the corrected v
    for field, rate in evolved:
        copy(idx, p[field], p[field + "0"])
        axpy(idx, p[field], 1.0, p[rate], 0.5 * dt)
    if "dv_xsph" in p:
        axpy(idx, p["x"], 1.0, p["dv_xsph"], 0.5 * dt)
    # y^{n+1} = 2 y^{n+1/2} - y^n
    for field, _ in evolved:
        axpy(idx, p[field], 2.0, p[field + "0"], -1.0)
    solver.wrap(state)
