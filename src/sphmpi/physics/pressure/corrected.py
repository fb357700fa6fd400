"""Corrected pressure gradient, a_i = -(1/rho_i) L_i sum_j V_j (p_j - p_i) grad_i W_ij.

The difference form with the kernel-gradient correction of Bonet & Lok (1999),
Comput. Methods Appl. Mech. Engrg. 180, 97, section 3 (Randles & Libersky 1996),
L_i = [sum_j V_j (x_j - x_i) (x) grad_i W_ij]^-1 and V = m / rho: the gradient is
exact for a linear pressure on any particle distribution, and a constant pressure
offset exerts no force.  The price is that the pair forces are not antisymmetric,
so linear momentum is conserved only to the accuracy of the gradient.  Meant for
internal (periodic) flows, e.g. with the continuity equation, whose mean density
may drift; where L_i is singular (fewer than ``dim`` independent neighbours) the
uncorrected difference form is used.
"""
from __future__ import annotations

from dataclasses import dataclass

from sphmpi.physics import linear
from sphmpi.physics.term import Snippet, Term


@dataclass(frozen=True)
class Params:
    """The corrected pressure gradient has no parameters."""


# The snippets' helpers: M g = b, or g = b (the uncorrected form) where M is singular.
solve1, solve2, solve3 = linear.solve1, linear.solve2, linear.solve3

TERM = Term(
    key="pressure.corrected",
    params=Params,
    reference="Bonet & Lok (1999), Comput. Methods Appl. Mech. Engrg. 180, 97, section 3",
    fields=("p", "rho", "a", "m"),
    dt_bound="force",
    helpers=("solve1", "solve2", "solve3"),
    slots={
        "forces": Snippet(
            writes=("a",), reads_i=("p", "rho"), reads_j=("m", "p", "rho"),
            init="""
                pg_m{d}{e} = 0.0
                pg_g{d} = 0.0
                """,
            pair="""
                pg_v = m_j / rho_j * fac_ij
                pg_m{d}{e} -= pg_v * dx{d} * dx{e}
                pg_g{d} += (p_j - p_i) * pg_v * dx{d}
                """,
            final="""
                {vec:pg_g} = pressure_solve{dim}({mat:pg_m}, {vec:pg_g}, True)
                acc_a{d} -= pg_g{d} / rho_i
                """),
    },
)
