"""Compiled per-particle updates shared by the integrators (fluid particles only)."""
from __future__ import annotations

import numba as nb


@nb.njit(cache=True)
def axpy(idx, y, a, x, b):
    """y[i] = a * y[i] + b * x[i] for i in idx (vector or scalar fields)."""
    if y.ndim == 1:
        for t in range(idx.shape[0]):
            i = idx[t]
            y[i] = a * y[i] + b * x[i]
    else:
        for t in range(idx.shape[0]):
            i = idx[t]
            for d in range(y.shape[1]):
                y[i, d] = a * y[i, d] + b * x[i, d]


@nb.njit(cache=True)
def copy(idx, dst, src):
    """dst[i] = src[i] for i in idx."""
    for t in range(idx.shape[0]):
        dst[idx[t]] = src[idx[t]]


@nb.njit(cache=True)
def wrap(idx, x, lower, period, follower):
    """Bring positions back into the period on axes with period > 0; ``follower``
    (positions saved earlier in the step, or None) moves by the same amount."""
    for t in range(idx.shape[0]):
        i = idx[t]
        for d in range(x.shape[1]):
            if period[d] > 0.0:
                s = x[i, d] - lower[d]
                if s < 0.0 or s >= period[d]:
                    s = s % period[d]
                    if s >= period[d]:  # rounding of a tiny negative s
                        s = 0.0
                    old = x[i, d]
                    x[i, d] = lower[d] + s
                    if follower is not None:
                        follower[i, d] += x[i, d] - old
