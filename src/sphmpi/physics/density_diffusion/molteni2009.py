"""delta-SPH density diffusion, D_i = delta h c0 sum_j psi_ij . grad_i W_ij V_j.

Molteni & Colagrossi (2009), Comput. Phys. Commun. 180, 861, eq. (12), with
psi_ij = 2 (rho_j - rho_i) (x_j - x_i) / (r_ij^2 + eta^2), eta = 0.1 h; summed over
fluid neighbours only.  Without the renormalised gradient of Antuono et al. (2010)
it does not vanish in a hydrostatic column, where it drives a small spurious flow.
"""
from __future__ import annotations

from dataclasses import dataclass

from sphmpi.config import option
from sphmpi.physics.term import Snippet, Term


@dataclass(frozen=True)
class Params:
    delta: float = option(0.1, doc="diffusion coefficient delta", ge=0.0, le=1.0)


def _constants(p, ctx):
    return {"coef": 2.0 * p.delta * ctx.h * ctx.c0, "eta2": 0.01 * ctx.h ** 2}


TERM = Term(
    key="density_diffusion.molteni2009",
    params=Params,
    reference="Molteni & Colagrossi (2009), Comput. Phys. Commun. 180, 861, eq. (12)",
    fields=("drho",),
    constants=_constants,
    slots={
        "density": Snippet(
            writes=("drho",), reads_i=("rho",), reads_j=("m", "rho", "kind"),
            pair="""
                if kind_j == 0:
                    acc_drho -= (density_diffusion_coef * (rho_j - rho_i) * fac_ij * r2
                                 / (r2 + density_diffusion_eta2) * m_j / rho_j)
                """),
    },
)
