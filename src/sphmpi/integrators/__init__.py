"""Time integrators over a Plan's evolved fields: ``kdk`` and ``pc``.

An integrator advances the fluid particles by one step given ``rates()``, a
callable that recomputes the accelerations and density rates of the current
state (cell list, stages); it never sees physics or MPI.
"""
from __future__ import annotations

from . import kdk, pc

SCHEMES = {"kdk": kdk.step, "pc": pc.step}
