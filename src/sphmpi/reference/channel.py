"""Start-up plane Poiseuille and Couette flow between parallel plates.

Both flows are the series solutions of Morris, Fox & Zhu (1997), J. Comput.
Phys. 136, 214-226, eqs. (21) and (22).  The plates are at y = 0 and y = L,
the flow is along x and the fluid is at rest at t = 0.  In both cases v_x(y, t)
solves the 1-D diffusion problem

    dv/dt = nu d2v/dy2 + F,    v(y, 0) = 0,

with F = 0 and v(L, t) = V0 for Couette flow, and v(0, t) = v(L, t) = 0 for
Poiseuille flow.  Writing eta = y / L and tau = pi^2 nu t / L^2:

Poiseuille (body force F along x), with odd k = 2n + 1, n = 0, 1, ...::

    v = F L^2 / nu * [ eta (1 - eta) / 2
                       - sum_k 4 / (pi^3 k^3) sin(k pi eta) exp(-k^2 tau) ]

Eq. (21) as printed is the negative of this (its steady part is
F/(2 nu) y (y - L)); the sign here makes F > 0 drive the flow towards +x.

Couette (upper plate moving at V0 from t = 0), n = 1, 2, ...::

    v = V0 * [ eta + sum_n 2 (-1)^n / (n pi) sin(n pi eta) exp(-n^2 tau) ]

Special times: ``t = 0`` returns the initial condition (zero) exactly, because
the series converge slowly there (the Couette series only conditionally, to a
step at the moving plate); ``t = np.inf`` returns the steady profile.

Unless ``terms`` is given, the series is truncated at the fewest terms for
which a bound on the omitted tail is below 1e-12 of the steady peak velocity
(F L^2 / (8 nu) for Poiseuille, V0 for Couette).  The bounds are stated at
:func:`_poiseuille_tail` and :func:`_couette_tail`.  Their length grows like
1 / sqrt(nu t / L^2) as t -> 0; beyond ``MAX_TERMS`` (only for Couette flow,
at nu t / L^2 below about 1e-12) a ValueError asks for ``terms`` explicitly.
Positions outside [0, L] raise ValueError.
"""
from __future__ import annotations

import math

import numpy as np

#: Tail of the series allowed, relative to the steady peak velocity.
RELATIVE_TOLERANCE = 1e-12
#: Refuse automatic truncations longer than this (only reached at tiny t > 0).
MAX_TERMS = 2_000_000
# Upper limit on the size of one (points x modes) block of sines, to bound memory.
_BLOCK_ELEMENTS = 1 << 20


def poiseuille_velocity(y, t, *, L, F, nu, terms=None):
    """Velocity v_x(y, t) of start-up plane Poiseuille flow.

    Morris, Fox & Zhu (1997), eq. (21), with the overall sign chosen so that
    the steady profile F/(2 nu) y (L - y) is positive for F > 0 (see the module
    docstring).

    Parameters
    ----------
    y : array_like
        Wall-normal positions, each in [0, L].
    t : float
        Time since the body force was switched on, t >= 0; ``np.inf`` gives
        the steady profile and ``0`` the rest state exactly.
    L : float
        Channel width (distance between the plates).
    F : float
        Body force per unit mass along x.
    nu : float
        Kinematic viscosity.
    terms : int, optional
        Number of odd modes k = 1, 3, ..., 2*terms - 1 to keep.  By default
        the fewest for which the omitted tail is below
        ``RELATIVE_TOLERANCE`` of the peak F L^2 / (8 nu).

    Returns
    -------
    numpy.ndarray or float
        v_x with the shape of ``y``.
    """
    eta, t = _check_channel_inputs(y, t, L=L, nu=nu)
    F = float(F)
    tau = math.pi**2 * nu * t / L**2
    if tau == 0.0:  # t == 0, or so small that no mode has decayed
        return _shaped(np.zeros_like(eta))
    steady = 0.5 * eta * (1.0 - eta)
    if tau == math.inf:
        return _shaped(F * L**2 / nu * steady)
    n_terms = _choose_terms(_poiseuille_tail, tau) if terms is None else _check_terms(terms)
    k = 2.0 * np.arange(n_terms) + 1.0
    amplitude = 4.0 / (math.pi**3 * k**3) * np.exp(-k**2 * tau)
    return _shaped(F * L**2 / nu * (steady - _sine_sum(eta, k, amplitude)))


def couette_velocity(y, t, *, L, V0, nu, terms=None):
    """Velocity v_x(y, t) of start-up plane Couette flow.

    Morris, Fox & Zhu (1997), eq. (22): lower plate at rest, upper plate
    (y = L) moving at V0 from t = 0.

    Parameters
    ----------
    y : array_like
        Wall-normal positions, each in [0, L].
    t : float
        Time since the plate started, t >= 0; ``np.inf`` gives the steady
        profile V0 y / L and ``0`` the rest state exactly (at t = 0 the plate
        itself, y = L, is also returned at rest).
    L : float
        Gap between the plates.
    V0 : float
        Speed of the upper plate.
    nu : float
        Kinematic viscosity.
    terms : int, optional
        Number of modes n = 1, ..., terms to keep.  By default the fewest for
        which the omitted tail is below ``RELATIVE_TOLERANCE`` of V0.

    Returns
    -------
    numpy.ndarray or float
        v_x with the shape of ``y``.
    """
    eta, t = _check_channel_inputs(y, t, L=L, nu=nu)
    V0 = float(V0)
    tau = math.pi**2 * nu * t / L**2
    if tau == 0.0:  # t == 0, or so small that no mode has decayed
        return _shaped(np.zeros_like(eta))
    if tau == math.inf:
        return _shaped(V0 * eta)
    n_terms = _choose_terms(_couette_tail, tau) if terms is None else _check_terms(terms)
    n = np.arange(1, n_terms + 1, dtype=float)
    sign = np.where(n % 2 == 0, 1.0, -1.0)
    amplitude = 2.0 * sign / (n * math.pi) * np.exp(-n**2 * tau)
    return _shaped(V0 * (eta + _sine_sum(eta, n, amplitude)))


def _poiseuille_tail(n_terms, tau):
    """Bound on the Poiseuille tail after ``n_terms`` modes, over the peak.

    The first omitted mode is K = 2 n_terms + 1.  Each mode is at most
    32 / (pi^3 k^3) exp(-k^2 tau) of the peak; exp(-k^2 tau) <= exp(-K^2 tau),
    and the odd-k sum of k^-3 from K on is at most K^-3 + 1 / (4 K^2)
    (compare each later term with half the integral of x^-3 over [k-2, k]).
    """
    K = 2.0 * n_terms + 1.0
    return 32.0 / math.pi**3 * math.exp(-K * K * tau) * (K**-3 + 0.25 * K**-2)


def _couette_tail(n_terms, tau):
    """Bound on the Couette tail after ``n_terms`` modes, over V0.

    The first omitted mode is M = n_terms + 1.  Each mode is at most
    2 / (n pi) exp(-n^2 tau) of V0; with 1/n <= 1/M and n^2 >= M n, the tail
    is below (2 / pi) / M * exp(-M^2 tau) / (1 - exp(-M tau)).
    """
    M = n_terms + 1.0
    return 2.0 / math.pi / M * math.exp(-M * M * tau) / -math.expm1(-M * tau)


def _choose_terms(tail_bound, tau):
    """Fewest terms whose tail bound is below ``RELATIVE_TOLERANCE``."""
    if tail_bound(0, tau) <= RELATIVE_TOLERANCE:
        return 0
    # The bounds decrease with the number of terms: bracket, then bisect.
    high = 1
    while tail_bound(high, tau) > RELATIVE_TOLERANCE:
        high *= 2
        if high > 2 * MAX_TERMS:
            raise ValueError(
                f"more than MAX_TERMS={MAX_TERMS} series terms are needed at "
                f"pi^2 nu t / L^2 = {tau:.3g}; pass terms= explicitly"
            )
    low = high // 2  # tail_bound(low) > tolerance (or low == 0, checked above)
    while high - low > 1:
        mid = (low + high) // 2
        if tail_bound(mid, tau) <= RELATIVE_TOLERANCE:
            high = mid
        else:
            low = mid
    if high > MAX_TERMS:
        raise ValueError(
            f"{high} series terms are needed at pi^2 nu t / L^2 = {tau:.3g}, "
            f"more than MAX_TERMS={MAX_TERMS}; pass terms= explicitly"
        )
    return high


def _sine_sum(eta, wavenumber, amplitude):
    """sum_j amplitude[j] sin(wavenumber[j] pi eta), in memory-bounded blocks."""
    flat = eta.ravel()
    total = np.zeros_like(flat)
    block = max(1, _BLOCK_ELEMENTS // max(1, flat.size))
    for start in range(0, wavenumber.size, block):
        stop = start + block
        phase = np.pi * np.multiply.outer(flat, wavenumber[start:stop])
        total += np.sin(phase) @ amplitude[start:stop]
    return total.reshape(eta.shape)


def _check_channel_inputs(y, t, *, L, nu):
    """Validate and return (y / L as a float array, t as a float)."""
    if not (math.isfinite(L) and L > 0.0):
        raise ValueError(f"L must be positive and finite, got {L!r}")
    if not (math.isfinite(nu) and nu > 0.0):
        raise ValueError(f"nu must be positive and finite, got {nu!r}")
    t = float(t)
    if not t >= 0.0:  # also rejects NaN
        raise ValueError(f"t must be >= 0, got {t!r}")
    y = np.asarray(y, dtype=float)
    outside = ~((y >= 0.0) & (y <= L))
    if outside.any():
        first = np.unravel_index(np.argmax(outside), y.shape)
        index = tuple(int(i) for i in first)
        raise ValueError(f"y must lie in [0, L={L}]; y at index {index} is {float(y[first])!r}")
    return y / L, t


def _check_terms(terms):
    if isinstance(terms, bool) or int(terms) != terms or terms < 0:
        raise ValueError(f"terms must be a non-negative integer, got {terms!r}")
    return int(terms)


def _shaped(values):
    """Return a 0-d result as a numpy scalar, anything else unchanged."""
    return values[()] if values.ndim == 0 else values
