"""Small linear solves for the kernel-gradient renormalisations, called inline by
the generated sweeps (terms list them as ``helpers``).

``solveN(M, b, keep)`` solves M g = b for the N x N matrix M given row by row
(Cramer's rule).  Where M is singular (|det M| at most 1e-6 of the product of
its diagonal, i.e. fewer than N independent neighbours, or not finite) it returns
b if ``keep``, else exact zeros (so a NaN in M goes no further).
The matrices the terms build, sum_j V_j (x_j - x_i) (x) grad_i W_ij, are
symmetric, so M and its transpose are the same system.
"""
from __future__ import annotations

__all__ = ["solve1", "solve2", "solve3"]

_SINGULAR = 1e-6  # |det M| below this fraction of the product of its diagonal


def solve1(m00, b0, keep):
    if abs(m00) > 0.0:
        return b0 / m00
    return b0 if keep else 0.0


def solve2(m00, m01, m10, m11, b0, b1, keep):
    det = m00 * m11 - m01 * m10
    if not abs(det) > _SINGULAR * abs(m00 * m11):
        return (b0, b1) if keep else (0.0, 0.0)
    return (m11 * b0 - m01 * b1) / det, (m00 * b1 - m10 * b0) / det


def solve3(m00, m01, m02, m10, m11, m12, m20, m21, m22, b0, b1, b2, keep):
    c00, c01, c02 = m11 * m22 - m12 * m21, m02 * m21 - m01 * m22, m01 * m12 - m02 * m11
    det = m00 * c00 + m01 * (m12 * m20 - m10 * m22) + m02 * (m10 * m21 - m11 * m20)
    if not abs(det) > _SINGULAR * abs(m00 * m11 * m22):
        return (b0, b1, b2) if keep else (0.0, 0.0, 0.0)
    c10, c11, c12 = m12 * m20 - m10 * m22, m00 * m22 - m02 * m20, m02 * m10 - m00 * m12
    c20, c21, c22 = m10 * m21 - m11 * m20, m01 * m20 - m00 * m21, m00 * m11 - m01 * m10
    return ((c00 * b0 + c01 * b1 + c02 * b2) / det, (c10 * b0 + c11 * b1 + c12 * b2) / det,
            (c20 * b0 + c21 * b1 + c22 * b2) / det)
