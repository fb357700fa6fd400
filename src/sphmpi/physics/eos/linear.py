"""Linear equation of state, p = c0^2 (rho - rho0) + p_b, with constant sound speed c0.

The first-order expansion of any barotropic law about rho0 (e.g. Morris, Fox &
Zhu 1997, J. Comput. Phys. 136, 214, eq. 5, with a reference density).  On wall
particles the inverse rho = rho0 + (p - p_b) / c0^2 gives the density; the wall
particle keeps its volume dx^d, so its mass follows that density.
"""
from __future__ import annotations

from dataclasses import dataclass

from sphmpi.config import option
from sphmpi.physics.term import Snippet, Term


@dataclass(frozen=True)
class Params:
    rho0: float = option(1000.0, doc="reference density", unit="kg/m^3", gt=0.0)
    c0: float = option(doc="speed of sound", unit="m/s", gt=0.0)
    background_pressure: float = option(0.0, doc="background pressure p_b", unit="Pa")


def _constants(p, ctx):
    return {"rho0": p.rho0, "c0": p.c0, "c02": p.c0 ** 2, "pb": p.background_pressure,
            "volume": ctx.dx ** ctx.dim}


TERM = Term(
    key="eos.linear",
    params=Params,
    reference="Morris, Fox & Zhu (1997), J. Comput. Phys. 136, 214, eq. (5)",
    fields=("p", "cs"),
    constants=_constants,
    dt_bound="acoustic",
    slots={
        "eos": Snippet(reads_i=("rho",), sets=("p", "cs"), final="""
            p[i] = eos_c02 * (rho[i] - eos_rho0) + eos_pb
            cs[i] = eos_c0
            """),
        "wall": Snippet(sets=("rho", "m", "cs"), final="""
            rho[i] = eos_rho0 + (p[i] - eos_pb) / eos_c02
            m[i] = rho[i] * eos_volume
            cs[i] = eos_c0
            """),
    },
)
