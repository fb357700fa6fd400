"""Decaying 2-D Taylor-Green vortex on a periodic square.

The set-up of Adami, Hu & Adams (2013), J. Comput. Phys. 241, 292-307,
section 4.1, on the unit square, generalised here to a periodic box of side L.
With wavenumber k = 2 pi / L, kinematic viscosity nu = U L / Re and decay rate
b = -2 nu k^2 = -8 pi^2 nu / L^2::

    u = -U exp(b t) cos(k x) sin(k y)
    v =  U exp(b t) sin(k x) cos(k y)
    p = -rho U^2 / 4 exp(2 b t) (cos(2 k x) + cos(2 k y))

This is an exact solution of the incompressible Navier-Stokes equations
(div u = 0, du/dt + (u . grad) u = -grad p / rho + nu lap u).  For L = 1 the
decay rate is b = -8 pi^2 U / Re, which is the paper's b = -8 pi^2 / Re for
the U = 1 used there.  The pressure is defined up to a constant; this one has
zero mean over the box (a weakly compressible run adds its background
pressure).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TaylorGreenField:
    """Taylor-Green velocity and pressure at the requested points.

    Attributes
    ----------
    u, v : numpy.ndarray
        Velocity components along x and y.
    p : numpy.ndarray
        Pressure (zero mean over the box).
    """

    u: np.ndarray
    v: np.ndarray
    p: np.ndarray


def decay_rate(*, Re, U=1.0, L=1.0):
    """Exponential decay rate b = -8 pi^2 nu / L^2 with nu = U L / Re.

    Adami, Hu & Adams (2013), section 4.1 (b = -8 pi^2 / Re for U = L = 1).
    """
    _check_positive(Re=Re, U=U, L=L)
    nu = U * L / Re
    return -8.0 * math.pi**2 * nu / L**2


def decay_factor(t, *, Re, U=1.0, L=1.0):
    """Velocity amplitude ratio exp(b t) at time ``t`` (vectorised over t).

    The maximum speed decays as ``U * decay_factor(t)`` and the kinetic energy
    as its square.  See :func:`decay_rate` for b.
    """
    return np.exp(decay_rate(Re=Re, U=U, L=L) * np.asarray(t, dtype=float))


def taylor_green(x, y, t, *, U, Re, rho=1.0, L=1.0):
    """Taylor-Green vortex velocity and pressure at points (x, y) and time t.

    Formulas in the module docstring (Adami, Hu & Adams 2013, section 4.1).

    Parameters
    ----------
    x, y : array_like
        Coordinates (broadcast against each other and ``t``); the field is
        periodic with period L in both directions.
    t : float or array_like
        Time.
    U : float
        Initial velocity amplitude.
    Re : float
        Reynolds number U L / nu.
    rho : float, optional
        Density multiplying the kinematic pressure.
    L : float, optional
        Side of the periodic box (1 in the paper).

    Returns
    -------
    TaylorGreenField
        Fields ``u``, ``v`` and ``p``.
    """
    x, y, t = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, y, t)))
    k = 2.0 * math.pi / L
    amplitude = U * decay_factor(t, Re=Re, U=U, L=L)
    u = -amplitude * np.cos(k * x) * np.sin(k * y)
    v = amplitude * np.sin(k * x) * np.cos(k * y)
    p = -0.25 * rho * amplitude**2 * (np.cos(2.0 * k * x) + np.cos(2.0 * k * y))
    return TaylorGreenField(u=u, v=v, p=p)


def _check_positive(**values):
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be positive and finite, got {value!r}")
