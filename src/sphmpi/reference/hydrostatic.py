"""Hydrostatic water column and the density that the Tait equation implies.

A column at rest under gravity g (acting along -y) with its free surface at
y = H has the gauge pressure p(y) = rho0 g (H - y).  A weakly compressible
solver in equilibrium carries, instead of a uniform density, the density for
which its equation of state returns that pressure.  For the Tait equation of
state used in SPH since Monaghan (1994), J. Comput. Phys. 110, 399-406,

    p = B ((rho / rho0)^gamma - 1) + p_background,   B = rho0 c0^2 / gamma,

the inverse is rho = rho0 (1 + (p - p_background) / B)^(1 / gamma).
"""
from __future__ import annotations

import math

import numpy as np


def hydrostatic_pressure(y, *, H, rho0, g):
    """Gauge pressure p = rho0 g (H - y) of a column with free surface at y = H.

    The linear law is returned as is for every y, including y > H (where it
    is negative); select the wetted points before comparing.

    Parameters
    ----------
    y : array_like
        Heights (gravity acts along -y).
    H : float
        Height of the free surface.
    rho0 : float
        Density (the incompressible value).
    g : float
        Magnitude of the gravitational acceleration, g > 0.

    Returns
    -------
    numpy.ndarray
        Pressure with the shape of ``y``.
    """
    return rho0 * g * (H - np.asarray(y, dtype=float))


def tait_density(p, *, rho0, c0, gamma=7.0, p_background=0.0):
    """Density for which the Tait equation of state gives pressure ``p``.

    Inverts p = B ((rho / rho0)^gamma - 1) + p_background with
    B = rho0 c0^2 / gamma (Monaghan 1994; see the module docstring).

    Parameters
    ----------
    p : array_like
        Pressure.
    rho0 : float
        Reference density.
    c0 : float
        Reference (numerical) speed of sound.
    gamma : float, optional
        Polytropic exponent, 7 for water.
    p_background : float, optional
        Constant added to the pressure by the equation of state.

    Returns
    -------
    numpy.ndarray
        Density with the shape of ``p``.

    Raises
    ------
    ValueError
        If some p - p_background <= -B, where no positive density exists.
    """
    for name, value in (("rho0", rho0), ("c0", c0), ("gamma", gamma)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be positive and finite, got {value!r}")
    B = rho0 * c0**2 / gamma
    ratio = 1.0 + (np.asarray(p, dtype=float) - p_background) / B
    if np.any(ratio <= 0.0):
        raise ValueError(
            f"pressure below p_background - B = {p_background - B!r} has no Tait density"
        )
    return rho0 * ratio ** (1.0 / gamma)
