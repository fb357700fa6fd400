"""Error norms between computed and reference values.

For errors e_i = computed_i - reference_i at N points with weights w_i >= 0
(all 1 unless given, e.g. particle volumes):

    L1   = sum_i w_i |e_i| / sum_i w_i
    L2   = sqrt( sum_i w_i e_i^2 / sum_i w_i )
    Linf = max over points with w_i > 0 of |e_i|

i.e. weighted means, so the values do not grow with the number of particles.
Given ``scale`` (e.g. the peak reference velocity), all three are divided by
it and become relative errors.

:func:`interpolate_reference` brings a tabulated reference series (such as a
digitised experiment) onto the sample times of a simulation first.
"""
from __future__ import annotations

import math

import numpy as np


def error_norms(computed, reference, *, scale=None, weights=None):
    """L1, L2 and Linf norms of ``computed - reference`` (see module docstring).

    Parameters
    ----------
    computed, reference : array_like
        Values of the same shape.
    scale : float, optional
        Positive divisor applied to all three norms.
    weights : array_like, optional
        Non-negative weights of the shape of ``computed``, not all zero.

    Returns
    -------
    dict
        ``{"L1": float, "L2": float, "Linf": float}``.

    Raises
    ------
    ValueError
        On mismatched shapes, empty input, a NaN or infinite entry (naming the
        array and the index of the first one), negative or all-zero weights,
        or a non-positive ``scale``.
    """
    computed = _finite_array(computed, "computed")
    reference = _finite_array(reference, "reference")
    if computed.shape != reference.shape:
        raise ValueError(f"shape mismatch: computed {computed.shape}, reference {reference.shape}")
    if computed.size == 0:
        raise ValueError("error norms of empty arrays are undefined")
    if weights is None:
        weights = np.ones_like(computed)
    else:
        weights = _finite_array(weights, "weights")
        if weights.shape != computed.shape:
            raise ValueError(f"shape mismatch: weights {weights.shape}, computed {computed.shape}")
        if np.any(weights < 0.0):
            raise ValueError(f"weights must be >= 0; first negative at {_first_index(weights < 0.0)}")
    total_weight = weights.sum()
    if not total_weight > 0.0:
        raise ValueError("weights must not all be zero")
    if scale is None:
        scale = 1.0
    elif not (math.isfinite(scale) and scale > 0.0):
        raise ValueError(f"scale must be positive and finite, got {scale!r}")

    magnitude = np.abs(computed - reference)
    return {
        "L1": float(np.sum(weights * magnitude) / total_weight / scale),
        "L2": float(math.sqrt(np.sum(weights * magnitude**2) / total_weight) / scale),
        "Linf": float(np.max(magnitude[weights > 0.0]) / scale),
    }


def interpolate_reference(t_ref, v_ref, t, *, outside="raise"):
    """Piecewise-linear interpolant of a reference series at times ``t``.

    The reference points are sorted by ``t_ref``; values that share one
    ``t_ref`` are replaced by their mean (digitised curves often repeat an
    abscissa).  Between the resulting points the interpolant is linear.

    Parameters
    ----------
    t_ref, v_ref : array_like
        Reference abscissae and values, 1-D, same length, finite.
    t : array_like
        Where to evaluate.
    outside : {"raise", "nan"}, optional
        What to do with ``t`` outside [min t_ref, max t_ref]: raise a
        ValueError (default) or return NaN there.  No extrapolation is done.

    Returns
    -------
    numpy.ndarray or float
        Interpolated values with the shape of ``t``.
    """
    if outside not in ("raise", "nan"):
        raise ValueError(f"outside must be 'raise' or 'nan', got {outside!r}")
    t_ref = _finite_array(t_ref, "t_ref")
    v_ref = _finite_array(v_ref, "v_ref")
    if t_ref.ndim != 1 or t_ref.shape != v_ref.shape or t_ref.size == 0:
        raise ValueError(
            f"t_ref and v_ref must be non-empty 1-D arrays of one length, "
            f"got shapes {t_ref.shape} and {v_ref.shape}"
        )
    t = _finite_array(t, "t")
    # np.unique sorts; the inverse map lets bincount average repeated abscissae.
    knots, owner = np.unique(t_ref, return_inverse=True)
    owner = owner.ravel()
    values = np.bincount(owner, weights=v_ref) / np.bincount(owner)

    beyond = (t < knots[0]) | (t > knots[-1])
    if outside == "raise" and beyond.any():
        first = _first_index(beyond)
        raise ValueError(
            f"t at index {first} = {float(t[first])!r} is outside the reference "
            f"range [{knots[0]!r}, {knots[-1]!r}]"
        )
    result = np.interp(t, knots, values)
    result = np.where(beyond, np.nan, result)
    return result[()] if result.ndim == 0 else result


def _finite_array(values, name):
    """``values`` as a float array; raise naming the first NaN or infinity."""
    array = np.asarray(values, dtype=float)
    bad = ~np.isfinite(array)
    if bad.any():
        index = _first_index(bad)
        raise ValueError(f"{name} has a non-finite value {float(array[index])!r} at index {index}")
    return array


def _first_index(mask):
    """Index of the first True entry: an int for 1-D (or 0-d) arrays, else a tuple."""
    if mask.ndim == 0:
        return ()
    flat = int(np.argmax(mask))
    if mask.ndim == 1:
        return flat
    return tuple(int(i) for i in np.unravel_index(flat, mask.shape))
