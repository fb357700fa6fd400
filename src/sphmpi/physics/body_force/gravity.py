"""Uniform body force (gravity), a_i += g."""
from __future__ import annotations

from dataclasses import dataclass

from sphmpi.config import option
from sphmpi.physics.term import Snippet, Term


@dataclass(frozen=True)
class Params:
    g: tuple[float, ...] = option(doc="acceleration vector, one value per dimension",
                                  unit="m/s^2")


def _constants(p, ctx):
    if len(p.g) != ctx.dim:
        raise ValueError(f"g has {len(p.g)} components; the scene is {ctx.dim}-D")
    return {f"g{d}": p.g[d] for d in range(ctx.dim)}


TERM = Term(
    key="body_force.gravity",
    params=Params,
    reference="uniform body force",
    fields=("a",),
    constants=_constants,
    dt_bound="force",
    slots={"forces": Snippet(writes=("a",), init="acc_a{d} += body_force_g{d}")},
)
