"""Generalised wall boundary with dummy particles (Adami, Hu & Adams 2012).

Each wall particle w takes, from its fluid neighbours f (J. Comput. Phys. 231,
7057, eqs. 22 and 27),

    p_w = (sum_f p_f W_wf + (g - a_w) . sum_f rho_f x_wf W_wf) / sum_f W_wf,
    v_hat_w = 2 v_w - sum_f v_f W_wf / sum_f W_wf          (no-slip),
    v_hat_w = sum_f v_f W_wf / sum_f W_wf                  (free-slip),

and its density from the equation of state (eq. 28).  Walls move with their
prescribed velocity v_w and no acceleration (a_w = 0).  A wall particle with no
fluid neighbour keeps p = 0 and v_hat = v_w.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from sphmpi.config import option
from sphmpi.physics.term import Snippet, Term


@dataclass(frozen=True)
class Params:
    slip: Literal["no_slip", "free_slip"] = option("no_slip",
                                                   doc="velocity condition on the walls")


def _constants(p, ctx):
    own, fluid = (2.0, -1.0) if p.slip == "no_slip" else (0.0, 1.0)
    return {"own": own, "fluid": fluid, **{f"g{d}": ctx.g[d] for d in range(ctx.dim)}}


TERM = Term(
    key="boundary.adami2012",
    params=Params,
    reference="Adami, Hu & Adams (2012), J. Comput. Phys. 231, 7057, eqs. (22), (27), (28)",
    fields=("p", "rho", "cs", "v", "v_hat", "m"),
    constants=_constants,
    slots={
        "wall": Snippet(
            reads_j=("p", "rho", "v"), needs_w=True, sets=("p", "v_hat"),
            init="""
                sw = 0.0
                sp = 0.0
                srho{d} = 0.0
                sv{d} = 0.0
                """,
            pair="""
                sw += w_ij
                sp += p_j * w_ij
                srho{d} += rho_j * dx{d} * w_ij
                sv{d} += v_j{d} * w_ij
                """,
            final="""
                if sw > 0.0:
                    sp += boundary_g{d} * srho{d}
                    p[i] = sp / sw
                    v_hat[i, {d}] = boundary_own * v[i, {d}] + boundary_fluid * sv{d} / sw
                else:
                    p[i] = 0.0
                    v_hat[i, {d}] = v[i, {d}]
                """),
    },
)
