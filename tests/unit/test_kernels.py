"""The seven properties every smoothing kernel must have, per kernel and dimension."""
import math

import numba
import numpy as np
import pytest

from sphmpi import kernels
from sphmpi.kernels import UnknownKernelError

CASES = [(name, dim) for name in kernels.names() for dim in (1, 2, 3)
         if not (name == "viscosity" and dim == 1)]
IDS = [f"{n}-{d}d" for n, d in CASES]
H = 0.7  # any h: the tests must not depend on h = 1


def radial_integral(fn, support, dim, h=H, nodes=64):
    """Integral over R^d of a radial function, Gauss-Legendre on each unit interval in q."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    total = 0.0
    for a in range(int(math.ceil(support))):
        lo, hi = a * h, min(a + 1, support) * h
        r = lo + (x + 1.0) * 0.5 * (hi - lo)
        total += np.sum(0.5 * (hi - lo) * w * kernels._sphere_area(dim) * r ** (dim - 1) * fn(r))
    return total


@pytest.fixture(params=CASES, ids=IDS)
def kernel(request):
    return kernels.get(*request.param)


def test_normalised(kernel):
    assert radial_integral(lambda r: kernel.w(r, H), kernel.support, kernel.dim) == \
        pytest.approx(1.0, abs=1e-10)


def test_compact_support(kernel):
    outside = np.linspace(kernel.support, 3 * kernel.support, 101) * H * (1 + 1e-12)
    assert np.all(kernel.w(outside, H) == 0.0)
    assert np.all(kernel.dwdr(outside, H) == 0.0)
    assert kernel.w((kernel.support - 1e-3) * H, H) > 0.0


def test_positive(kernel):
    r = np.linspace(1e-6, kernel.support * (1 - 1e-9), 4001) * H
    assert np.all(kernel.w(r, H) > 0.0)


def test_monotone_decreasing(kernel):
    r = np.linspace(1e-6, kernel.support, 4001) * H
    assert np.all(np.diff(kernel.w(r, H)) <= 0.0)
    assert np.all(kernel.dwdr(r, H) <= 1e-15 * kernel.w(r[0], H))


def test_even(kernel):
    """W(x) = W(-x) and grad W(-x) = -grad W(x), along -x (a central force)."""
    rng = np.random.default_rng(1)
    dx = rng.uniform(-1.0, 1.0, (200, kernel.dim)) * kernel.support * H
    r = np.linalg.norm(dx, axis=1)
    assert np.array_equal(kernel.w(np.linalg.norm(-dx, axis=1), H), kernel.w(r, H))
    g = kernel.gradient(dx, H)
    assert np.array_equal(kernel.gradient(-dx, H), -g)
    cross = g * (np.linalg.norm(dx, axis=1) ** 2)[:, None] - dx * np.sum(g * dx, axis=1)[:, None]
    assert np.allclose(cross, 0.0, atol=1e-12 * np.abs(g).max())


def breakpoints(kernel):
    """Where the piecewise shapes join, in units of h (all end at the support)."""
    return {"cubic_spline": (1.0, 2.0), "quintic_spline": (1.0, 2.0, 3.0)}.get(
        kernel.name, (kernel.support,))


def test_smooth(kernel):
    """W and dW/dr are continuous at every breakpoint and the support edge."""
    eps = 1e-8
    scale = kernel.w(0.1 * H, H)
    for b in breakpoints(kernel):
        r = np.array([b - eps, b + eps]) * H
        assert abs(np.diff(kernel.w(r, H))[0]) < 1e-6 * scale
        assert abs(np.diff(kernel.dwdr(r, H))[0]) < 1e-6 * scale / H


# Kernels whose documented defect is a jump of d2W/dr2 at a breakpoint (C^1 only
# there); all others have a continuous second derivative away from the origin.
SECOND_DERIVATIVE_JUMPS = {"gaussian": 3.0}


def test_second_derivative_matches_documentation(kernel):
    eps = 1e-8
    scale = kernel.w(0.1 * H, H) / H ** 2
    for b in breakpoints(kernel):
        r = np.array([b - eps, b + eps]) * H
        jump = abs(np.diff(kernel.d2wdr2(r, H))[0])
        if SECOND_DERIVATIVE_JUMPS.get(kernel.name) == b:
            assert jump > 1e-4 * scale
        else:
            assert jump < 1e-6 * scale


def test_origin_defects_are_as_documented(kernel):
    if kernel.smooth_at_origin:
        assert kernel.dwdr(0.0, H) == 0.0
        assert np.isfinite(kernel.laplacian(0.0, H))
    else:
        assert kernel.dwdr(1e-9 * H, H) < -1e-3 * kernel.w(0.5 * H, H) / H
        with pytest.raises(ValueError, match="no Laplacian at r = 0"):
            kernel.laplacian(np.array([0.0, 0.5]), H)
    assert np.isfinite(kernel.w(0.0, H)) == kernel.finite_at_origin


def test_delta_limit(kernel):
    """The smoothed value of a smooth function tends to it as h -> 0, at second order."""
    g = lambda r: np.exp(-(r / 0.5) ** 2)  # noqa: E731
    errors = []
    for hs in (0.04, 0.02, 0.01):
        conv = radial_integral(lambda r: kernel.w(r, hs) * g(r), kernel.support,
                               kernel.dim, h=hs)
        errors.append(abs(conv - g(0.0)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 5e-3
    assert np.all(orders >= 1.9), orders


def test_derivatives_match_finite_differences(kernel):
    r = np.linspace(0.05, kernel.support - 0.05, 97) * H + 1e-4
    eps = 1e-6 * H
    scale = kernel.w(0.05 * H, H)
    fd1 = (kernel.w(r + eps, H) - kernel.w(r - eps, H)) / (2 * eps)
    fd2 = (kernel.dwdr(r + eps, H) - kernel.dwdr(r - eps, H)) / (2 * eps)
    assert np.allclose(kernel.dwdr(r, H), fd1, atol=1e-6 * scale / H, rtol=1e-6)
    assert np.allclose(kernel.d2wdr2(r, H), fd2, atol=1e-5 * scale / H ** 2, rtol=1e-5)
    lap = kernel.d2wdr2(r, H) + (kernel.dim - 1) * kernel.dwdr(r, H) / r
    assert np.allclose(kernel.laplacian(r, H), lap, rtol=1e-12, atol=1e-12 * scale / H ** 2)


def test_shapes_compile_inline_with_numba(kernel):
    f = numba.njit(error_model="numpy")(kernel.f)
    q = np.linspace(0.01, kernel.support + 0.5, 37)
    assert np.allclose([f(v) for v in q], kernel.f(q), rtol=1e-14, atol=0.0)


def test_unknown_name_lists_known_kernels():
    with pytest.raises(UnknownKernelError) as err:
        kernels.get("cubic", 2)
    for name in kernels.names():
        assert name in str(err.value)


def test_undefined_dimension_is_an_error():
    with pytest.raises(UnknownKernelError, match="not defined in 1-D"):
        kernels.get("viscosity", 1)
    with pytest.raises(UnknownKernelError):
        kernels.get("cubic_spline", 4)


def test_names_are_the_documented_set():
    assert set(kernels.names()) == {"cubic_spline", "quintic_spline", "wendland_c2",
                                    "wendland_c4", "wendland_c6", "gaussian", "poly6",
                                    "spiky", "viscosity"}
