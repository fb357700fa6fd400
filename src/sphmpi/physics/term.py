"""What a physics term declares: its parameters, fields and source snippets.

A term is pure data.  The solver pipeline (:mod:`sphmpi.codegen.solver`) has fixed
*slots*, each one gather sweep over a set of targets:

``density_gradient``
    fluid targets, fluid neighbours: a gradient a density term needs first.
``density``
    fluid targets, all neighbours: summation density, or the density rate
    (continuity, diffusion); it runs before the equation of state, so that an
    integrator can advance the density between the two (see ``integrators.kdk``).
``eos``
    fluid targets, no neighbours: pressure and sound speed (a per-particle map;
    only ``final`` lines, which address the arrays directly, e.g. ``p[i]``).
``wall``
    wall targets, fluid neighbours: wall pressure and velocity (Adami 2012).
``forces``
    fluid targets, all neighbours: accelerations.

A term fills the slots it needs with :class:`Snippet` source lines; a slot with no
snippet is not generated.  In a snippet, ``name_i`` and ``name_j`` are the
fields of the target and the neighbour (components ``name_i0``, ``name_i1``
... for vector fields), ``acc_<field>`` the slot's accumulators, and a line with
``{d}`` is repeated for every dimension d.  Pair geometry: ``dx{d}`` (x_i - x_j),
``r``, ``r2``, ``w_ij`` (W), ``fac_ij`` (dW/dr / r, so grad_i W_ij = fac_ij dx;
zero for the self pair), ``kind_j``, and ``vshear_j{d}``: the neighbour's velocity
as a viscous term sees it (``v_hat`` on walls).  Run-time constants are read by the names
the term's :attr:`Term.constants` function returns, prefixed ``<family>_``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

__all__ = ["Snippet", "Term", "Context", "SLOTS"]

SLOTS = ("density_gradient", "density", "eos", "wall", "forces")


@dataclass(frozen=True)
class Snippet:
    """Source lines of one term in one slot."""

    pair: str = ""
    init: str = ""
    final: str = ""
    writes: tuple[str, ...] = ()      # fields accumulated (acc_<name>) and stored
    sets: tuple[str, ...] = ()        # fields ``final`` assigns directly (``p[i] = ...``)
    reads_i: tuple[str, ...] = ()
    reads_j: tuple[str, ...] = ()
    needs_w: bool = False             # the pair needs W_ij itself, not only its gradient


@dataclass(frozen=True)
class Context:
    """What a term's constants may depend on besides its own parameters."""

    dim: int
    h: float
    dx: float
    rho0: float
    c0: float
    g: tuple = ()


@dataclass(frozen=True)
class Term:
    """One physics contribution.

    Attributes
    ----------
    key : registry name ``family.variant``.
    params : frozen dataclass of the term's options (its scene table).
    reference : paper and equation.
    fields : particle fields the term needs allocated.
    evolves : fields it evolves in time (``rho`` for the continuity equation).
    slots : slot name -> :class:`Snippet`.
    constants : (params, Context) -> {name: float}; names without the family prefix.
    dt_bound : name of the time-step bound it brings (``acoustic``, ``force``,
        ``viscous``) or None.
    helpers : plain functions of the term's module that its snippets call, as
        ``<family>_<name>``; the generated module compiles them inline.
    """

    key: str
    params: type
    reference: str
    fields: tuple[str, ...] = ()
    evolves: tuple[str, ...] = ()
    slots: dict = field(default_factory=dict)
    constants: Callable | None = None
    dt_bound: str | None = None
    helpers: tuple[str, ...] = ()

    @property
    def family(self) -> str:
        return self.key.split(".")[0]

    def constant_values(self, params, context) -> dict:
        """The term's run-time constants, with the family prefix."""
        if self.constants is None:
            return {}
        return {f"{self.family}_{k}": float(v) for k, v in self.constants(params, context).items()}
