"""Dam break after Buchner (2002): pressure on the downstream wall at 0.2 H against the experiment.

Geometry read from the scene: H is the height of the first fluid box (the
initial column), the downstream wall is the inner face x_w = ``upper[0]`` of the
first wall block with a ``+x`` side, the floor is that block's ``lower[1]``;
gravity points along -y.  Time and pressure are scaled as the data are
(``sphmpi/reference/data/buchner_2d_dambreak_pressure.csv``):

    T = t sqrt(g / H),        P = (p - p_b) / (rho0 g H),

p_b the equation of state's background pressure, so P is the gauge pressure.

The probe sits at (x_w - dx/2, y_floor + 0.2 H): the experiment's transducer
is on the wall face, but the SPH fluid ends half a particle spacing before the
face (the nearest fluid particles at rest sit there, on the lattice of the
wall layers), so the probe is placed on that first row of fluid particles
rather than on the wall's edge.  The SPH pressure there is the Shepard average
of the fluid particles' pressures,

    p(x_probe) = sum_j p_j W_j V_j / sum_j W_j V_j,   V_j = m_j / rho_j,

over the fluid particles within the kernel support of the probe (wall
particles are left out: their pressures are extrapolated from the fluid, and
the average is normalised over the fluid alone).  A probe with no fluid in its
support reads 0 (dry wall, atmospheric pressure).  It is sampled every
``SAMPLE_DT`` in T (the first step at or after each sampling time; the final
state is sampled too) and compared with the data in :meth:`Comparison.errors`:

``pressure``
    L1, L2, Linf of P_sph(T_i) - P_i over the data points (T_i, P_i) with
    T_i in [first data point, min(T_end, ``T_MAX``)], P_sph linearly
    interpolated in the series (``interpolate_reference``); already divided by
    rho0 g H, i.e. in units of the hydrostatic pressure of the column.  The
    data are digitised scatter (unsorted, pre-impact noise of |P| up to 0.16,
    an impact peak near T = 2.7 and a second one near T = 5.8 from the
    plunging jet), so these norms also carry the experiment's own scatter.
``impact_onset``, ``impact_time``
    T_sph - T_exp (``error``; ``Linf`` is its modulus) for the first time P
    reaches ``IMPACT_THRESHOLD`` (onset) and for the first pressure peak: the
    largest P within ``PEAK_WINDOW`` in T after the onset.  The same rule is
    applied to the data (sorted by T): onset 2.512, peak 0.691 at T = 2.738.
``impact_peak``
    ``ratio`` P_sph,peak / P_exp,peak of the first peak (``Linf`` is
    |ratio - 1|).
``pressure_series``
    The SPH series ``{"T": [...], "P": [...]}``, every k-th sample so that at
    most ``SERIES_POINTS`` are kept (not a norm).

An impact the run has not reached (or whose peak window it has not finished)
is reported with ``None`` values and no norm.  A scene without what this needs
(2-D, gravity along -y, a fluid box, a ``+x`` wall) raises ValueError.

References
----------
B. Buchner, Green water on ship-type offshore structures, PhD thesis, TU Delft
(2002), appendix II; the digitised points of pysph's ``db_exp_data.py``.
"""
from __future__ import annotations

import math

import numpy as np

from .. import kernels
from ..diagnostics.norms import error_norms, interpolate_reference
from ..reference.experiments import load

__all__ = ["Comparison", "compare_series", "first_peak",
           "SAMPLE_DT", "T_MAX", "IMPACT_THRESHOLD", "PEAK_WINDOW", "SERIES_POINTS"]

#: Sampling interval of the probe, in T = t sqrt(g/H).
SAMPLE_DT = 0.01
#: Last T compared (the data end at T = 7.36).
T_MAX = 7.0
#: P that marks the impact: above the data's pre-impact scatter (|P| <= 0.163).
IMPACT_THRESHOLD = 0.25
#: T after the onset within which the first peak is sought.
PEAK_WINDOW = 0.5
#: Most samples kept in ``pressure_series``.
SERIES_POINTS = 400

DATA = "buchner_2d_dambreak_pressure"
REFERENCE = "Buchner 2002, wall pressure at 0.2 H (T = t sqrt(g/H), P = p / (rho g H))"


def first_peak(T, P, *, threshold=IMPACT_THRESHOLD, window=PEAK_WINDOW):
    """Onset and first peak of a pressure series, as defined in the module docstring.

    Parameters
    ----------
    T, P : array_like
        Times and pressures (scaled), sorted by T.
    threshold, window : float
        P that marks the onset, and the span in T after it searched for the peak.

    Returns
    -------
    tuple or None
        ``(T_onset, T_peak, P_peak)``, or ``(T_onset, None, None)`` when the
        series ends before ``T_onset + window``, or None without an onset.
    """
    T, P = np.asarray(T, float), np.asarray(P, float)
    above = np.flatnonzero(P >= threshold)
    if not len(above):
        return None
    onset = T[above[0]]
    if T[-1] < onset + window:
        return float(onset), None, None
    inside = np.flatnonzero((T >= onset) & (T <= onset + window))
    k = inside[np.argmax(P[inside])]
    return float(onset), float(T[k]), float(P[k])


def compare_series(T, P, *, t_max=T_MAX):
    """The errors of one SPH probe series (T, P) against Buchner's data (module docstring).

    Parameters
    ----------
    T, P : array_like
        The SPH series, scaled, sorted by T.
    t_max : float
        Last T compared (the series' own end if that is earlier).

    Returns
    -------
    dict
        ``pressure``, ``impact_onset``, ``impact_time``, ``impact_peak``,
        ``pressure_series`` and ``reference``.
    """
    T, P = np.asarray(T, float), np.asarray(P, float)
    data = load(DATA).columns
    T_data, P_data = data["T"], data["P"]
    out = {"reference": REFERENCE}
    keep = (T_data >= T[0]) & (T_data <= min(T[-1], t_max))
    if keep.any():
        sph = interpolate_reference(T, P, T_data[keep])
        out["pressure"] = {**error_norms(sph, P_data[keep]), "points": int(keep.sum()),
                           "T_range": [float(T_data[keep].min()), float(T_data[keep].max())]}
    else:  # the run ended before the first measured point
        out["pressure"] = {"points": 0}

    order = np.argsort(T_data, kind="stable")
    onset_exp, time_exp, peak_exp = first_peak(T_data[order], P_data[order])
    onset_sph, time_sph, peak_sph = first_peak(T, P) or (None, None, None)
    out["impact_onset"] = _difference(onset_sph, onset_exp)
    out["impact_time"] = _difference(time_sph, time_exp)
    out["impact_peak"] = {"P_sph": peak_sph, "P_reference": peak_exp,
                          "ratio": None if peak_sph is None else peak_sph / peak_exp}
    if peak_sph is not None:
        out["impact_peak"]["Linf"] = abs(peak_sph / peak_exp - 1.0)
    stride = max(1, math.ceil(len(T) / SERIES_POINTS))
    out["pressure_series"] = {"T": T[::stride].tolist(), "P": P[::stride].tolist()}
    return out


def _difference(sph, reference):
    entry = {"T_sph": sph, "T_reference": reference,
             "error": None if sph is None else sph - reference}
    if sph is not None:
        entry["Linf"] = abs(sph - reference)
    return entry


class Comparison:
    """Buchner wall-pressure comparison of one scene (see the module docstring)."""

    def __init__(self, scene, terms):
        if scene.dimension != 2:
            raise ValueError("the buchner_pressure comparison is 2-D")
        g = next((t.params.g for t in terms if t.key == "body_force.gravity"), None)
        if g is None or not (g[0] == 0.0 and g[1] < 0.0):
            raise ValueError("the buchner_pressure comparison needs gravity along -y")
        if not scene.fluid.boxes:
            raise ValueError("the buchner_pressure comparison needs a fluid box (the column)")
        walls = [b for b in (scene.wall.blocks if scene.wall else ()) if "+x" in b.sides]
        if not walls:
            raise ValueError("the buchner_pressure comparison needs a wall block with a "
                             "'+x' side (the downstream wall)")
        eos = next(t for t in terms if t.family == "eos").params
        box, wall = scene.fluid.boxes[0], walls[0]
        self.g = -float(g[1])
        self.H = box.upper[1] - box.lower[1]
        self.rho0 = eos.rho0
        self.background = getattr(eos, "background_pressure", 0.0)
        self.probe = np.array([wall.upper[0] - 0.5 * scene.dx, wall.lower[1] + 0.2 * self.H])
        self.kernel = kernels.get(scene.kernel.name, 2)
        self.h = scene.kernel.h_over_dx * scene.dx
        self.radius = self.kernel.support * self.h
        self.time_scale = math.sqrt(self.g / self.H)     # T = t * time_scale
        self.pressure_scale = self.rho0 * self.g * self.H
        self.sample_dt = SAMPLE_DT / self.time_scale     # in seconds
        self.next_sample = 0.0
        self.t, self.P = [], []

    def probe_pressure(self, particles, fluid):
        """Shepard average of the fluid pressure (gauge, in Pa) at the probe; 0 when dry."""
        x = particles["x"][fluid]
        # A box around the probe picks the few candidates without a neighbour search.
        near = fluid[np.all(np.abs(x - self.probe) < self.radius, axis=1)]
        if not len(near):
            return 0.0
        r = np.linalg.norm(particles["x"][near] - self.probe, axis=1)
        weight = self.kernel.w(r, self.h) * particles["m"][near] / particles["rho"][near]
        total = weight.sum()
        if not total > 0.0:
            return 0.0
        return float(weight @ (particles["p"][near] - self.background) / total)

    def observe(self, t, particles, fluid):
        """Sample the probe at the first step at or after each sampling time."""
        if t < self.next_sample * (1 - 1e-12):
            return
        self.t.append(t)
        self.P.append(self.probe_pressure(particles, fluid) / self.pressure_scale)
        # The next sampling time after t, so a long step does not bunch samples.
        self.next_sample = (math.floor(t / self.sample_dt * (1 + 1e-12)) + 1) * self.sample_dt

    @property
    def series(self):
        """The sampled (T, P) so far, as arrays."""
        return np.asarray(self.t) * self.time_scale, np.asarray(self.P)

    def errors(self, t, particles, fluid):
        if not self.t or t > self.t[-1]:  # the final state, unless just sampled
            self.t.append(t)
            self.P.append(self.probe_pressure(particles, fluid) / self.pressure_scale)
        T, P = self.series
        out = compare_series(T, P)
        out["probe"] = {"x": float(self.probe[0]), "y": float(self.probe[1]),
                        "H": float(self.H)}
        return out
