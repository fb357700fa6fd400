"""Tests of the error norms and the reference-series interpolation."""
import math

import numpy as np
import pytest

from sphmpi.diagnostics.norms import error_norms, interpolate_reference

COMPUTED = np.array([1.0, 2.0, 3.0, 4.0])
REFERENCE = np.ones(4)  # errors 0, 1, 2, 3


def test_norms_of_known_vectors():
    norms = error_norms(COMPUTED, REFERENCE)
    assert norms == pytest.approx({"L1": 1.5, "L2": math.sqrt(14 / 4), "Linf": 3.0})
    assert error_norms(REFERENCE, COMPUTED) == norms  # symmetric in sign
    assert error_norms(COMPUTED, COMPUTED) == {"L1": 0.0, "L2": 0.0, "Linf": 0.0}


def test_weighted_norms():
    norms = error_norms(COMPUTED, REFERENCE, weights=[1.0, 0.0, 0.0, 3.0])
    assert norms == pytest.approx({"L1": 9 / 4, "L2": math.sqrt(27 / 4), "Linf": 3.0})
    # Zero weight excludes a point from Linf too; only relative weights matter.
    assert error_norms(COMPUTED, REFERENCE, weights=[0, 1, 1, 0])["Linf"] == 2.0
    assert error_norms(COMPUTED, REFERENCE, weights=np.full(4, 1e-9)) == pytest.approx(
        error_norms(COMPUTED, REFERENCE)
    )


def test_scale_gives_relative_errors():
    norms = error_norms(COMPUTED, REFERENCE, scale=3.0)
    assert norms == pytest.approx({"L1": 0.5, "L2": math.sqrt(14 / 4) / 3, "Linf": 1.0})


def test_multidimensional_input():
    computed = COMPUTED.reshape(2, 2)
    assert error_norms(computed, REFERENCE.reshape(2, 2)) == pytest.approx(
        error_norms(COMPUTED, REFERENCE)
    )


def test_nan_is_rejected_with_its_index():
    with pytest.raises(ValueError, match=r"computed .* index 2"):
        error_norms([1.0, 2.0, np.nan, np.nan], REFERENCE)
    with pytest.raises(ValueError, match=r"reference .* index 0"):
        error_norms(COMPUTED, [np.nan, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"weights .* index 3"):
        error_norms(COMPUTED, REFERENCE, weights=[1.0, 1.0, 1.0, np.nan])
    with pytest.raises(ValueError, match=r"index \(1, 0\)"):
        error_norms([[1.0, 2.0], [np.inf, 4.0]], REFERENCE.reshape(2, 2))


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(computed=COMPUTED, reference=REFERENCE[:3]),
        dict(computed=[], reference=[]),
        dict(computed=COMPUTED, reference=REFERENCE, weights=[1, -1, 1, 1]),
        dict(computed=COMPUTED, reference=REFERENCE, weights=np.zeros(4)),
        dict(computed=COMPUTED, reference=REFERENCE, weights=[1, 1]),
        dict(computed=COMPUTED, reference=REFERENCE, scale=0.0),
        dict(computed=COMPUTED, reference=REFERENCE, scale=np.nan),
    ],
)
def test_invalid_input_is_rejected(kwargs):
    with pytest.raises(ValueError):
        error_norms(**kwargs)


def test_interpolation_sorts_and_averages_duplicates():
    t_ref = [2.0, 0.0, 1.0, 1.0]
    v_ref = [4.0, 0.0, 1.0, 3.0]  # at t = 1 the mean is 2
    np.testing.assert_allclose(
        interpolate_reference(t_ref, v_ref, [0.0, 0.5, 1.0, 1.5, 2.0]), [0.0, 1.0, 2.0, 3.0, 4.0]
    )
    value = interpolate_reference(t_ref, v_ref, 0.25)
    assert np.ndim(value) == 0 and value == pytest.approx(0.5)


def test_interpolation_outside_the_reference_range():
    with pytest.raises(ValueError, match=r"index 1 .* outside"):
        interpolate_reference([0.0, 1.0], [0.0, 1.0], [0.5, 1.5])
    result = interpolate_reference([0.0, 1.0], [0.0, 1.0], [-0.1, 0.5, 1.5], outside="nan")
    assert np.isnan(result[0]) and result[1] == 0.5 and np.isnan(result[2])
    with pytest.raises(ValueError):
        interpolate_reference([0.0, 1.0], [0.0, 1.0], 0.5, outside="clip")
    with pytest.raises(ValueError, match="t_ref"):
        interpolate_reference([0.0, np.nan], [0.0, 1.0], 0.5)
    with pytest.raises(ValueError):
        interpolate_reference([0.0, 1.0], [0.0, 1.0, 2.0], 0.5)
