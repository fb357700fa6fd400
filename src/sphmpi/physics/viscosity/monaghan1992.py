"""Artificial viscosity, a_i = -sum_j m_j Pi_ij grad_i W_ij.

Monaghan (1992), ARA&A 30, 543, eq. (4.1)-(4.2): for approaching pairs
(v_ij . x_ij < 0), Pi_ij = (-alpha c_ij mu_ij + beta mu_ij^2) / rho_ij with
mu_ij = h v_ij . x_ij / (r_ij^2 + 0.01 h^2) and pair means c_ij, rho_ij;
otherwise 0.  It conserves momentum and dissipates energy.
"""
from __future__ import annotations

from dataclasses import dataclass

from sphmpi.config import option
from sphmpi.physics.term import Snippet, Term


@dataclass(frozen=True)
class Params:
    alpha: float = option(0.02, doc="linear coefficient alpha", ge=0.0)
    beta: float = option(0.0, doc="quadratic coefficient beta", ge=0.0)


def _constants(p, ctx):
    return {"alpha": p.alpha, "beta": p.beta, "h": ctx.h, "eta2": 0.01 * ctx.h ** 2}


TERM = Term(
    key="viscosity.monaghan1992",
    params=Params,
    reference="Monaghan (1992), ARA&A 30, 543, eqs. (4.1)-(4.2)",
    fields=("a", "cs", "rho", "v", "m"),
    constants=_constants,
    slots={
        "forces": Snippet(
            writes=("a",), reads_i=("v", "rho", "cs"), reads_j=("m", "v", "rho", "cs"),
            pair="""
                vdx = 0.0
                vdx += (v_i{d} - v_j{d}) * dx{d}
                if vdx < 0.0:
                    mu = viscosity_h * vdx / (r2 + viscosity_eta2)
                    visc = (m_j * (viscosity_beta * mu - viscosity_alpha * 0.5 * (cs_i + cs_j)) * mu
                            / (0.5 * (rho_i + rho_j)) * fac_ij)
                    acc_a{d} -= visc * dx{d}
                """),
    },
)
