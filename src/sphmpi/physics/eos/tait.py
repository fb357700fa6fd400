"""Tait equation of state, p = B ((rho / rho0)^gamma - 1) + p_b, with B = rho0 c0^2 / gamma.

Monaghan (1994), J. Comput. Phys. 110, 399, eq. (3.2) (Batchelor 1967 form); the
background pressure p_b is the optional constant of Adami, Hu & Adams (2013).
The sound speed is c = c0 (rho / rho0)^((gamma - 1) / 2).  On wall particles the
inverse, rho = rho0 ((p - p_b) / B + 1)^(1 / gamma), gives the density from the
extrapolated wall pressure (Adami, Hu & Adams 2012, eq. 28); the wall particle
keeps its volume dx^d, so its mass follows that density.
"""
from __future__ import annotations

from dataclasses import dataclass

from sphmpi.config import option
from sphmpi.physics.term import Snippet, Term


@dataclass(frozen=True)
class Params:
    rho0: float = option(1000.0, doc="reference density", unit="kg/m^3", gt=0.0)
    c0: float = option(doc="reference (numerical) speed of sound", unit="m/s", gt=0.0)
    gamma: float = option(7.0, doc="polytropic exponent", ge=1.0)
    background_pressure: float = option(0.0, doc="background pressure p_b", unit="Pa")


def _constants(p, ctx):
    return {"rho0": p.rho0, "inv_rho0": 1.0 / p.rho0, "c0": p.c0, "gamma": p.gamma,
            "B": p.rho0 * p.c0 ** 2 / p.gamma, "pb": p.background_pressure,
            "volume": ctx.dx ** ctx.dim}


TERM = Term(
    key="eos.tait",
    params=Params,
    reference="Monaghan (1994), J. Comput. Phys. 110, 399, eq. (3.2)",
    fields=("p", "cs"),
    constants=_constants,
    dt_bound="acoustic",
    slots={
        "eos": Snippet(reads_i=("rho",), sets=("p", "cs"), final="""
            ratio = rho[i] * eos_inv_rho0
            p[i] = eos_B * (ratio ** eos_gamma - 1.0) + eos_pb
            cs[i] = eos_c0 * ratio ** (0.5 * (eos_gamma - 1.0))
            """),
        "wall": Snippet(sets=("rho", "m", "cs"), final="""
            ratio = ((p[i] - eos_pb) / eos_B + 1.0) ** (1.0 / eos_gamma)
            rho[i] = eos_rho0 * ratio
            m[i] = rho[i] * eos_volume
            cs[i] = eos_c0 * ratio ** (0.5 * (eos_gamma - 1.0))
            """),
    },
)
