"""The health monitor: cheap checks every step; a failure stops the run with a diagnosis.

Checked: NaN or Inf in any evolved field, density outside the scene's band,
particles leaving a non-periodic domain, the neighbour count exploding (max over
the initial mean) or collapsing (mean over the initial mean), dt below its floor
or falling by more than ``dt_drop`` within ``dt_window`` steps.  Nothing is ever
clamped: the report names the step, time, particle id and position, field and
value, and the last safe dt.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numba as nb
import numpy as np

__all__ = ["HealthError", "Monitor", "check_on_all_ranks"]

_REASONS = ("", "non-finite position", "non-finite velocity", "non-finite density",
            "density below the band", "density above the band", "left the domain")


class HealthError(RuntimeError):
    """A failed health check; ``report`` holds the diagnosis as a dict."""

    def __init__(self, report):
        self.report = report
        where = ""
        if "id" in report:
            where = f" at particle id {report['id']} (position {report['position']})"
        super().__init__(f"health check failed at step {report['step']}, t = {report['time']:.6g}: "
                         f"{report['reason']}{where}; {report['detail']}; "
                         f"last safe dt = {report['last_safe_dt']:.3g}")


@nb.njit(cache=True)
def _scan(idx, x, v, rho, rho_lo, rho_hi, lower, upper, periodic):
    """(reason code, particle index) of the first failure, or (0, -1)."""
    for t in range(idx.shape[0]):
        i = idx[t]
        for d in range(x.shape[1]):
            if not np.isfinite(x[i, d]):
                return 1, i
            if not np.isfinite(v[i, d]):
                return 2, i
        if not np.isfinite(rho[i]):
            return 3, i
        if rho[i] < rho_lo:
            return 4, i
        if rho[i] > rho_hi:
            return 5, i
        for d in range(x.shape[1]):
            if periodic[d] == 0 and (x[i, d] < lower[d] or x[i, d] > upper[d]):
                return 6, i
    return 0, -1


@dataclass
class Monitor:
    """Checks of one run; ``check`` raises :class:`HealthError`."""

    options: object          # sphmpi.scene.HealthOptions
    rho0: float
    lower: np.ndarray
    upper: np.ndarray
    periodic: np.ndarray     # int flags per axis
    initial_neighbours: float = 0.0

    def __post_init__(self):
        self._dts = deque(maxlen=self.options.dt_window + 1)
        self.last_safe_dt = float("nan")

    def state(self):
        """What a checkpoint keeps of the monitor (the dt history and the baselines)."""
        return {"dts": list(self._dts), "last_safe_dt": self.last_safe_dt,
                "initial_neighbours": self.initial_neighbours}

    def restore(self, saved):
        self._dts.clear()
        self._dts.extend(saved["dts"])
        self.last_safe_dt = saved["last_safe_dt"]
        self.initial_neighbours = saved["initial_neighbours"]

    def start(self, particles, fluid):
        self.initial_neighbours = float(np.mean(particles["nbrs"][fluid])) if len(fluid) else 0.0

    def check(self, particles, fluid, *, step, time, dt):
        """Raise HealthError when the state after ``step`` is unhealthy."""
        self.check_state(particles, fluid, step=step, time=time, dt=dt)
        self._check_neighbours_and_dt(particles, fluid, step=step, time=time, dt=dt)

    def check_state(self, particles, fluid, *, step, time, dt):
        """The per-particle checks alone (finite fields, density band, domain)."""
        o = self.options
        code, i = _scan(fluid, particles["x"], particles["v"], particles["rho"],
                        o.density_min * self.rho0, o.density_max * self.rho0,
                        self.lower, self.upper, self.periodic)
        base = {"step": step, "time": time, "last_safe_dt": self.last_safe_dt, "dt": dt}
        if code:
            field = {1: "x", 2: "v", 3: "rho", 4: "rho", 5: "rho", 6: "x"}[code]
            raise HealthError({**base, "reason": _REASONS[code], "field": field,
                               "value": np.asarray(particles[field][i]).tolist(),
                               "id": int(particles["id"][i]),
                               "position": particles["x"][i].tolist(),
                               "detail": f"{field} = {np.asarray(particles[field][i]).tolist()}"
                                         f" (band {o.density_min:g}..{o.density_max:g} rho0)"
                                         if code in (4, 5) else
                                         f"{field} = {np.asarray(particles[field][i]).tolist()}"})

    def _check_neighbours_and_dt(self, particles, fluid, *, step, time, dt):
        o = self.options
        base = {"step": step, "time": time, "last_safe_dt": self.last_safe_dt, "dt": dt}
        nbrs = particles["nbrs"][fluid]
        if self.initial_neighbours > 0 and len(nbrs):
            k = int(np.argmax(nbrs))
            if nbrs[k] > o.neighbours_growth * self.initial_neighbours:
                j = fluid[k]
                raise HealthError({**base, "reason": "neighbour count exploded", "field": "nbrs",
                                   "value": int(nbrs[k]), "id": int(particles["id"][j]),
                                   "position": particles["x"][j].tolist(),
                                   "detail": f"{int(nbrs[k])} neighbours, initial mean "
                                             f"{self.initial_neighbours:.1f}"})
            mean = float(np.mean(nbrs))
            if mean < o.neighbours_collapse * self.initial_neighbours:
                raise HealthError({**base, "reason": "neighbour count collapsed", "field": "nbrs",
                                   "value": mean, "detail": f"mean {mean:.2f} neighbours, "
                                   f"initial mean {self.initial_neighbours:.1f}"})
        if not (dt >= o.dt_min):
            raise HealthError({**base, "reason": "time step below its floor", "field": "dt",
                               "value": dt, "detail": f"dt = {dt:.3g} < dt_min = {o.dt_min:.3g}"})
        self._dts.append(dt)
        if len(self._dts) > 1 and max(self._dts) > o.dt_drop * dt:
            raise HealthError({**base, "reason": "time step collapsed", "field": "dt", "value": dt,
                               "detail": f"dt fell from {max(self._dts):.3g} to {dt:.3g} within "
                                         f"{o.dt_window} steps"})
        self.last_safe_dt = dt


def check_on_all_ranks(comm, check):
    """Run the health ``check`` on every rank; if it fails anywhere, fail everywhere
    with the report of the lowest failing rank (one small object, on failure only)."""
    report = None
    try:
        check()
    except HealthError as err:
        report = err.report
    first = int(comm.min(comm.rank if report is not None else comm.size))
    if first < comm.size:
        raise HealthError(comm.bcast_object(report, root=first))
