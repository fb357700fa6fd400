"""Tests of the analytic reference solutions and the reference data loader."""
import math
from importlib import resources

import numpy as np
import pytest

from sphmpi.reference import experiments
from sphmpi.reference.channel import couette_velocity, poiseuille_velocity
from sphmpi.reference.hydrostatic import hydrostatic_pressure, tait_density
from sphmpi.reference.taylor_green import decay_factor, decay_rate, taylor_green

# Morris, Fox & Zhu (1997) section 5 parameters.
L, NU, F, V0 = 1e-3, 1e-6, 2e-4, 2.5e-5
DIFFUSION_TIME = L**2 / NU
POISEUILLE_PEAK = F * L**2 / (8 * NU)
Y = np.linspace(0.0, L, 41)


def poiseuille(y, t, **kwargs):
    return poiseuille_velocity(y, t, L=L, F=F, nu=NU, **kwargs)


def couette(y, t, **kwargs):
    return couette_velocity(y, t, L=L, V0=V0, nu=NU, **kwargs)


# --- start-up Poiseuille and Couette flow -----------------------------------

@pytest.mark.parametrize("s", [1e-4, 0.01, 0.1, 1.0])
def test_channel_boundary_conditions(s):
    t = s * DIFFUSION_TIME
    ends = np.array([0.0, L])
    np.testing.assert_allclose(poiseuille(ends, t), 0.0, atol=1e-12 * POISEUILLE_PEAK)
    np.testing.assert_allclose(couette(ends, t), [0.0, V0], atol=1e-12 * V0)


def test_channel_initial_condition():
    assert np.array_equal(poiseuille(Y, 0.0), np.zeros_like(Y))
    assert np.array_equal(couette(Y, 0.0), np.zeros_like(Y))
    # The series itself at a tiny time: the fluid has barely moved (v ~ F t).
    t = 1e-9 * DIFFUSION_TIME
    assert np.max(np.abs(poiseuille(Y, t))) < 1e-6 * POISEUILLE_PEAK
    np.testing.assert_allclose(poiseuille(Y[1:-1], t), F * t, rtol=1e-3)
    # Couette: outside a diffusion layer of width ~ sqrt(nu t) at the plate.
    interior = Y[Y <= 0.9 * L]
    assert np.max(np.abs(couette(interior, 1e-6 * DIFFUSION_TIME))) < 1e-10 * V0


def test_channel_steady_limit():
    steady_poiseuille = F / (2 * NU) * Y * (L - Y)
    np.testing.assert_allclose(poiseuille(Y, np.inf), steady_poiseuille, rtol=0, atol=1e-20)
    np.testing.assert_allclose(couette(Y, np.inf), V0 * Y / L, rtol=0, atol=1e-20)
    late = 10 * DIFFUSION_TIME
    np.testing.assert_allclose(poiseuille(Y, late), steady_poiseuille, atol=1e-12 * POISEUILLE_PEAK)
    np.testing.assert_allclose(couette(Y, late), V0 * Y / L, atol=1e-12 * V0)
    assert poiseuille(0.5 * L, np.inf) == pytest.approx(POISEUILLE_PEAK, rel=1e-14)


@pytest.mark.parametrize("s", [0.02, 0.1])
def test_channel_solves_diffusion_equation(s):
    t = s * DIFFUSION_TIME
    y = np.linspace(0.1 * L, 0.9 * L, 9)
    hy, ht = 2e-4 * L, 2e-5 * DIFFUSION_TIME
    for velocity, force, rate_scale in (
        (poiseuille, F, F),
        (couette, 0.0, V0 * NU / L**2),
    ):
        v_t = (velocity(y, t + ht) - velocity(y, t - ht)) / (2 * ht)
        v_yy = (velocity(y + hy, t) - 2 * velocity(y, t) + velocity(y - hy, t)) / hy**2
        residual = v_t - NU * v_yy - force
        assert np.max(np.abs(residual)) < 1e-5 * rate_scale
        assert np.max(np.abs(v_t)) > 0.1 * rate_scale  # still evolving: a real check


@pytest.mark.parametrize("s", [1e-4, 0.01, 0.3])
def test_channel_automatic_truncation_is_converged(s):
    t = s * DIFFUSION_TIME
    np.testing.assert_allclose(
        poiseuille(Y, t), poiseuille(Y, t, terms=200_000), rtol=0, atol=2e-12 * POISEUILLE_PEAK
    )
    np.testing.assert_allclose(couette(Y, t), couette(Y, t, terms=200_000), rtol=0, atol=2e-12 * V0)


def test_channel_scaling_and_shape():
    # v(y, t; L, F, nu) = F L^2 / nu * v(y / L, nu t / L^2; 1, 1, 1)
    unit = poiseuille_velocity(Y / L, 0.05, L=1.0, F=1.0, nu=1.0)
    np.testing.assert_allclose(poiseuille(Y, 0.05 * DIFFUSION_TIME), F * L**2 / NU * unit, rtol=1e-12,
                               atol=1e-15 * POISEUILLE_PEAK)
    grid = np.stack([Y, Y[::-1]])
    assert poiseuille(grid, 1.0).shape == grid.shape
    assert np.ndim(couette(0.5 * L, 1.0)) == 0
    assert poiseuille(L / 3, 1.0, terms=0) == pytest.approx(F / (2 * NU) * (L / 3) * (2 * L / 3))


def test_channel_rejects_bad_input():
    with pytest.raises(ValueError, match="index"):
        poiseuille([0.0, 1.5 * L], 1.0)
    with pytest.raises(ValueError):
        couette(Y, -1.0)
    with pytest.raises(ValueError):
        couette(Y, 1.0, terms=-3)
    with pytest.raises(ValueError):
        poiseuille_velocity(Y, 1.0, L=L, F=F, nu=0.0)


# --- Taylor-Green vortex ------------------------------------------------------

TG = dict(U=2.0, Re=50.0, rho=1000.0, L=0.5)


def test_taylor_green_initial_field_and_decay():
    x, y = np.meshgrid(np.linspace(0, 0.5, 20, endpoint=False), np.linspace(0, 0.5, 20, endpoint=False))
    k = 2 * math.pi / TG["L"]
    field = taylor_green(x, y, 0.0, **TG)
    np.testing.assert_allclose(field.u, -TG["U"] * np.cos(k * x) * np.sin(k * y), atol=1e-14)
    np.testing.assert_allclose(field.v, TG["U"] * np.sin(k * x) * np.cos(k * y), atol=1e-14)
    assert abs(field.p.mean()) < 1e-9 * TG["rho"] * TG["U"] ** 2
    later = taylor_green(x, y, 0.3, **TG)
    nu = TG["U"] * TG["L"] / TG["Re"]
    np.testing.assert_allclose(later.u, field.u * math.exp(-8 * math.pi**2 * nu / TG["L"] ** 2 * 0.3),
                               atol=1e-14)
    np.testing.assert_allclose(later.p, field.p * decay_factor(0.3, Re=50.0, U=2.0, L=0.5) ** 2, atol=1e-9)
    # Unit box, U = 1: the paper's b = -8 pi^2 / Re.
    assert decay_rate(Re=100.0) == pytest.approx(-8 * math.pi**2 / 100.0)
    np.testing.assert_allclose(decay_factor([0.0, 1.0], Re=100.0), [1.0, math.exp(-0.08 * math.pi**2)])


def test_taylor_green_is_divergence_free_and_solves_navier_stokes():
    rng = np.random.default_rng(7)
    x, y = rng.uniform(0, TG["L"], size=(2, 25))
    t, h, dt = 0.05, 1e-4, 1e-5
    rho, U, k = TG["rho"], TG["U"], 2 * math.pi / TG["L"]
    nu = U * TG["L"] / TG["Re"]

    def at(dx=0.0, dy=0.0, dtime=0.0):
        return taylor_green(x + dx, y + dy, t + dtime, **TG)

    c, e, w, n, s = at(), at(dx=h), at(dx=-h), at(dy=h), at(dy=-h)
    later, earlier = at(dtime=dt), at(dtime=-dt)
    divergence = (e.u - w.u + n.v - s.v) / (2 * h)
    assert np.max(np.abs(divergence)) < 1e-6 * U * k
    for name, p_gradient in (("u", (e.p - w.p) / (2 * h)), ("v", (n.p - s.p) / (2 * h))):
        q = lambda f: getattr(f, name)  # noqa: E731 - the component under test
        q_t = (q(later) - q(earlier)) / (2 * dt)
        advection = c.u * (q(e) - q(w)) / (2 * h) + c.v * (q(n) - q(s)) / (2 * h)
        laplacian = (q(e) + q(w) + q(n) + q(s) - 4 * q(c)) / h**2
        residual = q_t + advection + p_gradient / rho - nu * laplacian
        assert np.max(np.abs(residual)) < 1e-5 * U**2 * k
        assert np.max(np.abs(advection)) > 0.1 * U**2 * k * decay_factor(t, Re=50.0, U=2.0, L=0.5) ** 2


# --- hydrostatic column and Tait density --------------------------------------

def test_hydrostatic_pressure():
    p = hydrostatic_pressure(np.array([0.0, 0.25, 1.0]), H=1.0, rho0=1000.0, g=9.81)
    np.testing.assert_allclose(p, [9810.0, 7357.5, 0.0])


def test_tait_density_inverts_the_equation_of_state():
    rho0, c0, gamma, p_background = 1000.0, 20.0, 7.0, 50.0
    B = rho0 * c0**2 / gamma
    rho = np.array([990.0, 1000.0, 1010.0, 1050.0])
    p = B * ((rho / rho0) ** gamma - 1) + p_background
    np.testing.assert_allclose(tait_density(p, rho0=rho0, c0=c0, p_background=p_background), rho, rtol=1e-13)
    assert tait_density(0.0, rho0=rho0, c0=c0) == pytest.approx(rho0)
    # Denser at the bottom of a column, by about rho0 g H / c0^2 relatively.
    bottom = tait_density(hydrostatic_pressure(0.0, H=1.0, rho0=rho0, g=9.81), rho0=rho0, c0=100.0)
    assert bottom / rho0 - 1 == pytest.approx(9.81 / 100.0**2, rel=0.01)
    with pytest.raises(ValueError):
        tait_density(-2 * B, rho0=rho0, c0=c0)


# --- experimental and benchmark data ------------------------------------------

EXPECTED_COLUMNS = {
    "buchner_2d_dambreak_pressure": ["T", "P"],
    "ghia_re100_u": ["y", "u"],
    "ghia_re100_v": ["x", "v"],
    "ghia_re1000_u": ["y", "u"],
    "ghia_re1000_v": ["x", "v"],
    "kleefsman_spheric2_pressure_P1": ["T", "P"],
    "kleefsman_spheric2_pressure_P3": ["T", "P"],
    "koshizuka_oka_front": ["series", "T", "Z"],
    "lobovsky_pressure": ["probe", "T", "P"],
    "martin_moyce_front": ["case_a_inch", "T", "Z"],
}


def test_data_directory_is_found_through_the_package():
    directory = resources.files("sphmpi.reference") / "data"
    assert directory.is_dir()
    assert sorted(experiments.available()) == sorted(EXPECTED_COLUMNS)


@pytest.mark.parametrize("name", sorted(EXPECTED_COLUMNS))
def test_every_data_set_loads_with_its_columns(name):
    data = experiments.load(name)
    assert data.name == name
    assert list(data.columns) == EXPECTED_COLUMNS[name]
    lengths = {values.size for values in data.columns.values()}
    assert len(lengths) == 1 and lengths.pop() >= 10
    for values in data.columns.values():
        assert values.dtype == float and np.all(np.isfinite(values))
    assert data.source.startswith("Source:")
    assert "\n" in data.source and "#" not in data.source.splitlines()[0][:1]


def test_data_values_and_selection():
    front = experiments.load("martin_moyce_front")
    assert (front["case_a_inch"][0], front["T"][0], front["Z"][0]) == (1.125, 0.849, 1.245)
    assert front.select("case_a_inch", 1.125)["T"].size == 10
    assert front.select("case_a_inch", 2.25)["T"].size == 15
    cavity = experiments.load("ghia_re100_u")
    assert (cavity["y"][0], cavity["u"][0]) == (1.0, 1.0)  # the lid
    experiment = experiments.load("koshizuka_oka_front").select("series", 0)
    assert experiment["T"].size == 9 and experiment["Z"][0] == 1.0
    assert "T = t*sqrt(2 g / a)" in front.source
    assert "t*sqrt(g/H)" in experiments.load("lobovsky_pressure").source
    with pytest.raises(ValueError, match="values are"):
        front.select("case_a_inch", 3.0)


def test_unknown_name_lists_known_ones():
    with pytest.raises(ValueError, match="martin_moyce_front") as info:
        experiments.load("martin_moyce")
    assert all(name in str(info.value) for name in EXPECTED_COLUMNS)


def test_non_numeric_column_stays_text(tmp_path, monkeypatch):
    (tmp_path / "mixed.csv").write_text("# Source: test\nlabel, x\nfirst, 1.5\nsecond, 2\n")
    monkeypatch.setattr(experiments, "_data_directory", lambda: tmp_path)
    data = experiments.load("mixed")
    assert data.columns["label"].tolist() == ["first", "second"]
    np.testing.assert_array_equal(data.columns["x"], [1.5, 2.0])
    assert data.source == "Source: test"
