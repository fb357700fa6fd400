"""XSPH: particles move with a velocity smoothed over their neighbours.

dx_i/dt = v_i + eps sum_j m_j / rho_ij (v_j - v_i) W_ij, rho_ij = (rho_i + rho_j)/2,
over fluid neighbours (Monaghan 1989, J. Comput. Phys. 82, 1, eq. 2.6).  The
correction is kept in ``dv_xsph`` and added to the drift by the integrators; the
momentum equation is unchanged.
"""
from __future__ import annotations

from dataclasses import dataclass

from sphmpi.config import option
from sphmpi.physics.term import Snippet, Term


@dataclass(frozen=True)
class Params:
    eps: float = option(0.5, doc="smoothing factor epsilon", ge=0.0, le=1.0)


def _constants(p, ctx):
    return {"eps": p.eps}


TERM = Term(
    key="transport.xsph",
    params=Params,
    reference="Monaghan (1989), J. Comput. Phys. 82, 1, eq. (2.6)",
    fields=("dv_xsph", "m", "rho", "v"),
    constants=_constants,
    slots={
        "forces": Snippet(
            writes=("dv_xsph",), reads_i=("rho", "v"), reads_j=("m", "rho", "v", "kind"),
            needs_w=True,
            pair="""
                if kind_j == 0:
                    smooth = transport_eps * 2.0 * m_j / (rho_i + rho_j) * w_ij
                    acc_dv_xsph{d} += smooth * (v_j{d} - v_i{d})
                """),
    },
)
