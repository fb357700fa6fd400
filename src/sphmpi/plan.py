"""Scene -> Plan: everything a run allocates, computes, sends and writes, as pure data.

The Plan is derived from the terms a scene names and nothing else: fields to
allocate, the slots (neighbour sweeps and per-particle maps) to generate, the
fields each sweep must find valid on neighbours (the halo fields of the MPI
layer), the evolved fields, the time-step bounds and the output fields.  What
the scene does not name is listed in ``left_out``.  No Numba, no MPI here.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass

from . import kernels, registry
from .fields import FIELDS
from .physics.term import Context

__all__ = ["Plan", "Stage", "make_plan", "constant_values", "context"]

#: Slots in pipeline order and their targets / neighbours.
SLOT_TARGETS = {"density_gradient": ("fluid", "fluid"), "density": ("fluid", "all"),
                "eos": ("fluid", None),
                "wall": ("wall", "fluid"), "forces": ("fluid", "all")}
BASE_FIELDS = ("id", "kind", "x", "v", "m", "rho", "nbrs")
DT_BOUNDS = ("acoustic", "force", "viscous")


@dataclass(frozen=True)
class Stage:
    """One generated slot: a gather sweep (neighbours set) or a per-particle map.

    ``halo_fields`` must be valid on halo particles before the stage runs: what a
    sweep reads on neighbours, or the inputs of a per-particle map, which runs on
    the halo too (so its outputs are recomputed there instead of sent).
    ``produces`` is what the stage changes on its targets: its accumulated
    ``writes`` and the fields its final lines set directly.
    """

    slot: str
    targets: str
    neighbours: str | None
    terms: tuple[str, ...]
    writes: tuple[str, ...]
    halo_fields: tuple[str, ...]
    produces: tuple[str, ...] = ()


@dataclass(frozen=True)
class Plan:
    """Immutable, hashable description of one run's structure (not its numbers)."""

    name: str
    dim: int
    kernel: str
    support: float
    terms: tuple[str, ...]
    sets: tuple[str, ...]
    fields: tuple[str, ...]
    stages: tuple[Stage, ...]
    evolved: tuple[str, ...]
    dt_bounds: tuple[str, ...]
    output_fields: tuple[str, ...]
    constants: tuple[str, ...]
    periodic: tuple[int, ...]
    scheme: str
    density_update: str       # kdk: "trapezoid" or "end"
    skin: float               # Verlet skin of the neighbour list, a fraction of the support
    fixed_dt: bool
    left_out: tuple[tuple[str, tuple[str, ...]], ...]

    def to_dict(self):
        return asdict(self)

    def describe(self):
        """Human-readable printout for ``sphmpi plan``."""
        lines = [f"plan for scene {self.name!r}: {self.dim}-D, kernel {self.kernel} "
                 f"(support {self.support:g} h), integrator {self.scheme}"
                 f"{' (density rate after the drift)' if self.density_update == 'end' else ''}, "
                 f"{'fixed' if self.fixed_dt else 'adaptive'} dt",
                 "  neighbours:  " + (f"list of the pairs within {1 + self.skin:g} x support, "
                                      f"rebuilt after a move of {self.skin / 2:g} x support"
                                      if self.skin else "list rebuilt every step"),
                 f"  sets:        {', '.join(self.sets)}",
                 f"  terms:       {', '.join(self.terms)}",
                 f"  fields:      {', '.join(self.fields)}",
                 f"  evolved:     {', '.join(self.evolved)}",
                 f"  dt bounds:   {', '.join(self.dt_bounds) or 'none (fixed dt)'}",
                 f"  output:      {', '.join(self.output_fields)}",
                 f"  periodic:    {', '.join('xyz'[a] for a in self.periodic) or 'none'}",
                 "  stages:"]
        for s in self.stages:
            over = f"over {s.neighbours} neighbours" if s.neighbours else "per particle"
            lines.append(f"    {s.slot:<8} {s.targets} targets, {over}; terms "
                         f"{', '.join(s.terms)}; produces {', '.join(s.produces) or '-'}; "
                         f"halo fields {', '.join(s.halo_fields) or '-'}")
        lines.append("  left out:")
        for what, names in self.left_out:
            lines.append(f"    {what:<9} {', '.join(names) or '-'}")
        return "\n".join(lines)

    def to_json(self):
        return json.dumps(self.to_dict(), indent=2)


def _reads(snippet, has_walls):
    """Fields a snippet reads on neighbours; ``vshear`` is v, or v_hat on walls."""
    reads = set(snippet.reads_j)
    if "vshear" in reads:
        reads.discard("vshear")
        reads.update(("v", "v_hat", "kind") if has_walls else ("v",))
    return reads


def make_plan(scene, terms):
    """The Plan of ``scene`` with its checked ``terms`` (from :func:`sphmpi.scene.parse_scene`)."""
    declared = [registry.load_term(t.family, t.variant) for t in terms]
    keys = tuple(t.key for t in terms)
    has_walls = scene.wall is not None
    fields = set(BASE_FIELDS)
    for term in declared:
        fields.update(term.fields)
    evolved = ["x", "v"]
    for term in declared:
        evolved += [f for f in term.evolves if f not in evolved]
    if scene.integrator.scheme == "pc":
        fields.update(f"{f}0" for f in evolved)
    elif "rho" in evolved and scene.integrator.density == "trapezoid":
        fields.add("drho0")
    if scene.neighbours.skin:
        fields.add("x_build")

    stages = []
    for slot, (targets, neighbours) in SLOT_TARGETS.items():
        if slot == "wall" and not has_walls:
            continue
        members = [(key, term) for key, term in zip(keys, declared) if slot in term.slots]
        if not members and slot != "forces":
            continue
        writes, sets, halo = [], [], {"x"} if neighbours else set()
        for _, term in members:
            snippet = term.slots[slot]
            writes += [w for w in snippet.writes if w not in writes]
            sets += [s for s in snippet.sets if s not in sets]
            halo |= _reads(snippet, has_walls) if neighbours else set(snippet.reads_i)
        if has_walls and (neighbours == "fluid" or slot == "forces"):
            halo.add("kind")
        produces = tuple(dict.fromkeys(writes + sets + (["nbrs"] if slot == "forces" else [])))
        stages.append(Stage(slot, targets, neighbours, tuple(k for k, _ in members),
                            tuple(writes), tuple(sorted(halo)), produces))
    fields.update(f for s in stages for f in s.halo_fields)

    ordered_fields = tuple(f for f in FIELDS if f in fields)
    unknown_out = [f for f in scene.output.fields if f not in fields]
    if unknown_out:
        raise ValueError(f"output.fields names {unknown_out}, which this scene does not "
                         f"compute; available: {', '.join(ordered_fields)}")
    output = tuple(dict.fromkeys(("id", "x", *scene.output.fields)))

    bounds = () if scene.time.dt is not None else tuple(
        b for b in DT_BOUNDS if any(t.dt_bound == b for t in declared))
    constants = []
    ctx = context(scene, terms)
    for term, choice in zip(declared, terms):
        constants += list(term.constant_values(choice.params, ctx))
    named_slots = {s.slot for s in stages}
    all_terms = [f"{f}.{v}" for f, vs in registry.TERMS.items() for v in vs]
    left_out = (("terms", tuple(k for k in all_terms if k not in keys)),
                ("fields", tuple(f for f in FIELDS if f not in fields)),
                ("stages", tuple(s for s in SLOT_TARGETS if s not in named_slots)),
                ("dt bounds", tuple(b for b in DT_BOUNDS if b not in bounds)),
                ("sets", () if has_walls else ("wall",)))
    support = kernels.get(scene.kernel.name, scene.dimension).support
    return Plan(name=scene.name, dim=scene.dimension, kernel=scene.kernel.name,
                support=support, terms=keys, sets=("fluid", "wall") if has_walls else ("fluid",),
                fields=ordered_fields, stages=tuple(stages), evolved=tuple(evolved),
                dt_bounds=bounds, output_fields=output, constants=tuple(constants),
                periodic=tuple(sorted(scene.domain.periodic)), scheme=scene.integrator.scheme,
                density_update=scene.integrator.density, skin=scene.neighbours.skin,
                fixed_dt=scene.time.dt is not None, left_out=left_out)


def context(scene, terms):
    """The :class:`Context` terms compute their constants from."""
    eos = next(t for t in terms if t.family == "eos").params
    gravity = next((t.params.g for t in terms if t.key == "body_force.gravity"),
                   (0.0,) * scene.dimension)
    return Context(dim=scene.dimension, h=scene.kernel.h_over_dx * scene.dx, dx=scene.dx,
                   rho0=eos.rho0, c0=eos.c0, g=tuple(gravity))


def constant_values(plan, scene, terms):
    """The run-time constants, in the order of ``plan.constants``."""
    ctx = context(scene, terms)
    values = {}
    for choice in terms:
        values.update(registry.load_term(choice.family, choice.variant)
                      .constant_values(choice.params, ctx))
    return [values[name] for name in plan.constants]
