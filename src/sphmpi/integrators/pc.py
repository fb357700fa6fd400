"""Predictor-corrector (Monaghan 1989, J. Comput. Phys. 82, 1, eq. 4.1-4.3).

Predict to the half step with the last rates, evaluate the rates there, correct
the half step with them and extrapolate: y^{n+1} = 2 y^{n+1/2} - y^n for
y = x, v, rho.  One rate evaluation per step; second order.  The positions
drift with the velocity, plus the XSPH correction, or with the transport
velocity v + dt/2 a_bg (Adami, Hu & Adams 2013), which at the evaluation is
v* + dt/2 a_bg for the artificial-stress term.
"""
from __future__ import annotations

from .updates import axpy, copy


def step(state, solver, dt):
    """Advance ``state`` by dt with ``solver``'s rates at the predicted state."""
    p, idx = state.particles, state.fluid
    evolved = [("v", "a")] + [("rho", "drho")] * ("drho" in state.evolved_rates)
    for field in ["x"] + [f for f, _ in evolved]:
        copy(idx, p[field + "0"], p[field])

    def drift(velocity):
        """x = x^n + dt/2 (velocity + correction)."""
        copy(idx, p["x"], p["x0"])
        if "v_adv" in p:
            copy(idx, p["v_adv"], velocity)
            axpy(idx, p["v_adv"], 1.0, p["a_bg"], 0.5 * dt)
            velocity = p["v_adv"]
        axpy(idx, p["x"], 1.0, velocity, 0.5 * dt)
        if "dv_xsph" in p:
            axpy(idx, p["x"], 1.0, p["dv_xsph"], 0.5 * dt)

    # predictor: y* = y^n + dt/2 rate^n, x with v^n
    drift(p["v0"])
    for field, rate in evolved:
        axpy(idx, p[field], 1.0, p[rate], 0.5 * dt)
    if "v_adv" in p:  # the transport velocity the evaluation sees
        copy(idx, p["v_adv"], p["v"])
        axpy(idx, p["v_adv"], 1.0, p["a_bg"], 0.5 * dt)
    solver.rates(state)
    idx = state.fluid
    # corrector: y^{n+1/2} = y^n + dt/2 rate^{n+1/2}; x with the corrected v
    for field, rate in evolved:
        copy(idx, p[field], p[field + "0"])
        axpy(idx, p[field], 1.0, p[rate], 0.5 * dt)
    drift(p["v"])
    # y^{n+1} = 2 y^{n+1/2} - y^n
    for field in ["x"] + [f for f, _ in evolved]:
        axpy(idx, p[field], 2.0, p[field + "0"], -1.0)
