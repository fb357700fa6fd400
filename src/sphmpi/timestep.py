"""Adaptive time step: the minimum of the active terms' bounds.

* acoustic (an equation of state): dt <= cfl h / max_i (c_i + |v_i|)
  (Monaghan 1992, ARA&A 30, 543, section 10, with the flow speed added);
* force (pressure or body force): dt <= f_a sqrt(h / max_i |a_i|)
  (Monaghan 1989, J. Comput. Phys. 82, 1, eq. 2.12);
* viscous (laminar viscosity): dt <= f_nu h^2 / nu (Morris, Fox & Zhu 1997, eq. 17).

The coefficients are the scene's ``time.cfl`` (0.25), ``time.force_factor``
(0.25) and ``time.viscous_factor`` (0.125).  Reductions run over owned fluid
particles in a fixed order, so the result does not depend on thread count.
"""
from __future__ import annotations

import math

import numba as nb

__all__ = ["signal_and_force", "bound"]


@nb.njit(cache=True)
def signal_and_force(idx, cs, v, a):
    """(max c_i + |v_i|, max |a_i|) over the particles idx (cs may be empty)."""
    smax = 0.0
    amax = 0.0
    for t in range(idx.shape[0]):
        i = idx[t]
        v2 = 0.0
        a2 = 0.0
        for d in range(v.shape[1]):
            v2 += v[i, d] * v[i, d]
            a2 += a[i, d] * a[i, d]
        s = math.sqrt(v2) + (cs[i] if cs.shape[0] else 0.0)
        smax = max(smax, s)
        amax = max(amax, a2)
    return smax, math.sqrt(amax)


def bound(bounds, *, h, time, signal, accel, nu):
    """The time step allowed by ``bounds`` (names) and the bound that sets it."""
    candidates = {}
    if "acoustic" in bounds and signal > 0.0:
        candidates["acoustic"] = time.cfl * h / signal
    if "force" in bounds and accel > 0.0:
        candidates["force"] = time.force_factor * math.sqrt(h / accel)
    if "viscous" in bounds:
        candidates["viscous"] = time.viscous_factor * h * h / nu
    if not candidates:
        raise ValueError("no time-step bound is active and no fixed dt is given")
    name = min(candidates, key=candidates.get)
    return candidates[name], name
