"""Pressure gradient, a_i = -sum_j m_j (p_i / rho_i^2 + p_j / rho_j^2) grad_i W_ij.

The symmetric form conserves linear and angular momentum exactly (Monaghan 1992,
ARA&A 30, 543, eq. 3.2).  Wall neighbours enter with their extrapolated pressure
and density (Adami, Hu & Adams 2012).
"""
from __future__ import annotations

from dataclasses import dataclass

from sphmpi.physics.term import Snippet, Term


@dataclass(frozen=True)
class Params:
    """The pressure gradient has no parameters."""


TERM = Term(
    key="pressure.symmetric",
    params=Params,
    reference="Monaghan (1992), ARA&A 30, 543, eq. (3.2)",
    fields=("p", "rho", "a", "m"),
    dt_bound="force",
    slots={
        "forces": Snippet(
            writes=("a",), reads_i=("p", "rho"), reads_j=("m", "p", "rho"),
            pair="""
                pf = m_j * (p_i / (rho_i * rho_i) + p_j / (rho_j * rho_j)) * fac_ij
                acc_a{d} -= pf * dx{d}
                """),
    },
)
