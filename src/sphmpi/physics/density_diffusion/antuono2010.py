"""delta-SPH density diffusion with the renormalised density gradient (Antuono et al. 2010).

D_i = delta h c0 sum_j psi_ij . grad_i W_ij V_j over fluid neighbours, with
(Antuono, Colagrossi, Marrone & Molteni 2010, Comput. Phys. Commun. 181, 532,
eqs. 4-5)

    psi_ij = 2 [(rho_j - rho_i) - (grad rho^L_i + grad rho^L_j)/2 . (x_j - x_i)]
             (x_j - x_i) / (r_ij^2 + eta^2),
    grad rho^L_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j,
    L_i = [sum_j (x_j - x_i) (x) grad_i W_ij V_j]^-1        (renormalisation).

Unlike Molteni & Colagrossi (2009) it vanishes for a linear density, so a
hydrostatic column stays at rest.  Where the renormalisation matrix is singular
(fewer than ``dim`` independent neighbours, e.g. an isolated splash particle) the
gradient is taken as zero there, which is Molteni's form; it is counted in no
error norm and documented here rather than hidden.
"""
from __future__ import annotations

from dataclasses import dataclass

from sphmpi.config import option
from sphmpi.physics import linear
from sphmpi.physics.term import Snippet, Term


@dataclass(frozen=True)
class Params:
    delta: float = option(0.1, doc="diffusion coefficient delta", ge=0.0, le=1.0)


def _constants(p, ctx):
    return {"coef": 2.0 * p.delta * ctx.h * ctx.c0, "eta2": 0.01 * ctx.h ** 2}


# The snippets' helpers: M g = b, or g = 0 (Molteni's form) where M is singular.
solve1, solve2, solve3 = linear.solve1, linear.solve2, linear.solve3

TERM = Term(
    key="density_diffusion.antuono2010",
    params=Params,
    reference="Antuono et al. (2010), Comput. Phys. Commun. 181, 532, eqs. (4)-(5)",
    fields=("drho", "grad_rho"),
    constants=_constants,
    helpers=("solve1", "solve2", "solve3"),
    slots={
        "density_gradient": Snippet(
            writes=("grad_rho",), reads_i=("rho",), reads_j=("m", "rho"),
            init="m{d}{e} = 0.0",
            pair="""
                vg = m_j / rho_j * fac_ij
                m{d}{e} -= vg * dx{d} * dx{e}
                acc_grad_rho{d} += (rho_j - rho_i) * vg * dx{d}
                """,
            final="{vec:acc_grad_rho} = "
                  "density_diffusion_solve{dim}({mat:m}, {vec:acc_grad_rho}, False)"),
        "density": Snippet(
            writes=("drho",), reads_i=("rho", "grad_rho"), reads_j=("m", "rho", "grad_rho", "kind"),
            pair="""
                if kind_j == 0:
                    gdx = 0.0
                    gdx += 0.5 * (grad_rho_i{d} + grad_rho_j{d}) * dx{d}
                    acc_drho -= (density_diffusion_coef * ((rho_j - rho_i) + gdx) * fac_ij * r2
                                 / (r2 + density_diffusion_eta2) * m_j / rho_j)
                """),
    },
)
