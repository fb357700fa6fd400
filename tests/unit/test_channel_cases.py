"""The Poiseuille, Couette and lid-driven cavity cases and their comparisons.

Each case runs five steps through the CLI; each comparison is checked on
synthetic states whose errors are known: the exact series (error ~ 0), the
series plus a uniform offset, constant and linear fields in the cavity.
"""
import json
import math
import pathlib

import numpy as np
import pytest

from sphmpi import cli
from sphmpi.comparisons import make_comparison
from sphmpi.diagnostics.norms import error_norms
from sphmpi.geometry import fill_box
from sphmpi.io import read_snapshot
from sphmpi.reference.channel import couette_velocity, poiseuille_velocity
from sphmpi.reference.experiments import load
from sphmpi.scene import load_scene

CASES = pathlib.Path(__file__).resolve().parents[2] / "cases"
QUANTITIES = {"poiseuille_2d": ("velocity_x", "velocity_y"),
              "couette_2d": ("velocity_x", "velocity_y"),
              "lid_driven_cavity_2d": ("u_vertical_centreline", "v_horizontal_centreline")}


def _scene(case, *overrides):
    return load_scene(CASES / f"{case}.toml", overrides=overrides)


def _fluid_state(scene, velocity):
    """Particle arrays of the scene's fluid lattice with ``velocity(x)`` (n, 2), all fluid."""
    box = scene.fluid.boxes[0]
    x = fill_box(box.lower, box.upper, scene.dx)
    rho = np.full(len(x), 1000.0)
    particles = {"x": x, "v": velocity(x), "rho": rho, "m": rho * scene.dx**2}
    return particles, np.arange(len(x))


# --- the cases, five steps each ---------------------------------------------------

@pytest.mark.parametrize("case", sorted(QUANTITIES))
def test_case_runs_and_reports_its_errors(case, tmp_path, capsys):
    out = tmp_path / case
    status = cli.main(["run", str(CASES / f"{case}.toml"), "--out", str(out),
                       "--max-steps", "5", "--quiet"])
    capsys.readouterr()
    assert status == 0
    card = json.loads((out / "run.json").read_text())
    assert card["steps"] == 5
    for quantity in QUANTITIES[case]:
        norms = card["errors"][quantity]
        assert set(norms) == {"L1", "L2", "Linf"}
        assert all(math.isfinite(norms[k]) for k in norms)
    assert isinstance(card["errors"]["reference"], str)
    final = read_snapshot(card["final_snapshot"])
    assert {"fluid", "wall"} <= set(final.sets)
    assert len(final.sets["fluid"]["x"]) == card["n_particles"]["fluid"]


# --- Poiseuille ---------------------------------------------------------------------

def test_poiseuille_exact_series_has_no_error():
    scene, terms = _scene("poiseuille_2d")
    comparison = make_comparison(scene, terms)
    L, F, nu, t = 1e-3, 2e-4, 1e-6, 0.07
    particles, fluid = _fluid_state(scene, lambda x: np.column_stack(
        [poiseuille_velocity(x[:, 1], t, L=L, F=F, nu=nu), np.zeros(len(x))]))
    errors = comparison.errors(t, particles, fluid)
    assert comparison.peak == pytest.approx(F * L**2 / (8 * nu))
    for quantity in ("velocity_x", "velocity_y"):
        assert max(errors[quantity].values()) < 1e-12


def test_poiseuille_uniform_offset_is_its_own_error():
    scene, terms = _scene("poiseuille_2d")
    comparison = make_comparison(scene, terms)
    offset = 0.004 * comparison.peak
    particles, fluid = _fluid_state(scene, lambda x: np.column_stack(
        [comparison.exact(x[:, 1], np.inf) + offset, np.full(len(x), -offset)]))
    errors = comparison.errors(np.inf, particles, fluid)
    for quantity in ("velocity_x", "velocity_y"):
        for norm in ("L1", "L2", "Linf"):
            assert errors[quantity][norm] == pytest.approx(0.004, rel=1e-9)


def test_poiseuille_reads_a_shifted_channel_from_the_walls():
    scene, terms = _scene("poiseuille_2d",
                          "wall.blocks[0].lower=[0.0, 1.0e-3]", "wall.blocks[0].upper=[5.0e-4, 2.0e-3]")
    comparison = make_comparison(scene, terms)
    assert (comparison.channel.y0, comparison.channel.y1) == (1e-3, 2e-3)
    y = np.array([1e-3, 1.5e-3, 2e-3])
    assert comparison.exact(y, np.inf) == pytest.approx([0.0, comparison.peak, 0.0], abs=1e-18)


@pytest.mark.parametrize("override, message", [
    ("physics.body_force.gravity.g=[0.0, 0.0]", "body force along x"),
    ("wall.blocks[0].velocity=[1.0e-5, 0.0]", "both plates at rest"),
    ("wall.blocks[0].sides=['-y', '+y', '-x']", "normal to y only"),
    ("domain.periodic=[]", "periodic"),
])
def test_poiseuille_refuses_a_scene_it_cannot_judge(override, message):
    scene, terms = _scene("poiseuille_2d", override)
    with pytest.raises(ValueError, match=message):
        make_comparison(scene, terms)


def test_poiseuille_needs_the_laminar_viscosity():
    scene, terms = _scene("poiseuille_2d")
    terms = tuple(t for t in terms if t.family != "viscosity")
    with pytest.raises(ValueError, match="morris1997"):
        make_comparison(scene, terms)


# --- Couette ------------------------------------------------------------------------

def test_couette_exact_series_has_no_error():
    scene, terms = _scene("couette_2d")
    comparison = make_comparison(scene, terms)
    t = 0.03
    particles, fluid = _fluid_state(scene, lambda x: np.column_stack(
        [couette_velocity(x[:, 1], t, L=1e-3, V0=2.5e-5, nu=1e-6), np.zeros(len(x))]))
    errors = comparison.errors(t, particles, fluid)
    assert comparison.V0 == 2.5e-5
    assert max(errors["velocity_x"].values()) < 1e-12


def test_couette_superposes_a_moving_lower_plate():
    scene, terms = _scene("couette_2d", "wall.blocks[0].velocity=[-1.0e-5, 0.0]")
    comparison = make_comparison(scene, terms)
    y = np.linspace(0.0, 1e-3, 11)
    steady = -1e-5 + (2.5e-5 + 1e-5) * y / 1e-3
    assert comparison.exact(y, np.inf) == pytest.approx(steady, abs=1e-18)
    assert comparison.exact(y, 0.0) == pytest.approx(np.zeros_like(y))
    particles, fluid = _fluid_state(scene, lambda x: np.column_stack(
        [comparison.exact(x[:, 1], np.inf) + 5e-8, np.zeros(len(x))]))
    assert comparison.errors(np.inf, particles, fluid)["velocity_x"]["L2"] == pytest.approx(
        5e-8 / 2.5e-5)


@pytest.mark.parametrize("override, message", [
    ("wall.blocks[1].velocity=[0.0, 0.0]", "plate moving along x"),
    ("wall.blocks[1].velocity=[2.5e-5, 1.0e-6]", "along x only"),
    ("physics.body_force.gravity.g=[1.0e-4, 0.0]", "no body force along x"),
    ("wall.blocks[1].upper=[5.0e-4, -1.0e-3]", "above"),
])
def test_couette_refuses_a_scene_it_cannot_judge(override, message):
    scene, terms = _scene("couette_2d", override)
    with pytest.raises(ValueError, match=message):
        make_comparison(scene, terms)


# --- lid-driven cavity ----------------------------------------------------------------

def _constant_field_errors(u, v):
    """Errors of the constant field (u, v) against the Re = 100 tables, lid speed 1."""
    out = {}
    for quantity, name, column, value in (("u_vertical_centreline", "ghia_re100_u", "u", u),
                                          ("v_horizontal_centreline", "ghia_re100_v", "v", v)):
        data = load(name)
        s = data["y" if column == "u" else "x"]
        inside = (s > 0) & (s < 1)
        out[quantity] = error_norms(np.full(inside.sum(), value), data[column][inside])
    return out


def test_cavity_constant_field_errors_are_the_ghia_values():
    scene, terms = _scene("lid_driven_cavity_2d")
    comparison = make_comparison(scene, terms)
    particles, fluid = _fluid_state(scene, lambda x: np.tile([0.1, -0.05], (len(x), 1)))
    errors = comparison.errors(1.0, particles, fluid)
    for quantity, expected in _constant_field_errors(0.1, -0.05).items():
        for norm in ("L1", "L2", "Linf"):
            assert errors[quantity][norm] == pytest.approx(expected[norm], rel=1e-12)
    assert "u_vertical_centreline_mean" not in errors  # the run never reached the window


def test_cavity_mean_profiles_average_the_last_fifth_of_the_run():
    scene, terms = _scene("lid_driven_cavity_2d", "time.t_end=2.0")
    comparison = make_comparison(scene, terms)
    particles, fluid = _fluid_state(scene, lambda x: np.zeros((len(x), 2)))
    # t = 1 is before the window [1.6, 2]; the two later states average to (0.1, -0.05).
    for t, velocity in ((1.0, [5.0, 5.0]), (1.7, [0.3, 0.05]), (2.0, [-0.1, -0.15])):
        particles["v"][:] = velocity
        comparison.observe(t, particles, fluid)
    errors = comparison.errors(2.0, particles, fluid)
    for quantity, expected in _constant_field_errors(0.1, -0.05).items():
        for norm in ("L1", "L2", "Linf"):
            assert errors[f"{quantity}_mean"][norm] == pytest.approx(expected[norm], rel=1e-9)


def test_cavity_samples_at_the_reference_points():
    # A linear field is reproduced, up to the quintic spline's ~1e-4 dx lattice error,
    # where the kernel support stays inside the fluid: with dx = 0.005 at every
    # tabulated interior point.
    scene, terms = _scene("lid_driven_cavity_2d", "dx=0.005", "kernel.name='quintic_spline'",
                          "kernel.h_over_dx=1.0")
    comparison = make_comparison(scene, terms)
    particles, fluid = _fluid_state(scene, lambda x: x[:, ::-1].copy())
    for pts, _, component in comparison.points().values():
        sampled = comparison.sample(particles, fluid, pts)
        assert sampled[:, component] == pytest.approx(pts[:, 1 - component], abs=1e-5)


def test_cavity_scales_by_the_lid_speed_and_tracks_steadiness():
    scene, terms = _scene("lid_driven_cavity_2d", "wall.blocks[1].velocity=[2.0, 0.0]",
                          "physics.viscosity.morris1997.nu=0.02")
    comparison = make_comparison(scene, terms)
    assert (comparison.lid, comparison.Re) == (2.0, 100.0)
    data = load("ghia_re100_u")
    particles, fluid = _fluid_state(scene, lambda x: np.zeros((len(x), 2)))
    for t in (1.0, 2.0):
        particles["v"][:, 0] = t
        comparison.observe(t, particles, fluid)
    errors = comparison.errors(2.0, particles, fluid)
    inside = (data["y"] > 0) & (data["y"] < 1)
    assert errors["u_vertical_centreline"]["Linf"] == pytest.approx(
        np.max(np.abs(2.0 - 2.0 * data["u"][inside])) / 2.0)
    # K(2) = 4 K(1); K(1.6) interpolates to 0.4 K(1) + 0.6 K(2).
    assert errors["steadiness"]["kinetic_energy_change"] == pytest.approx(1 - (0.4 + 2.4) / 4)


@pytest.mark.parametrize("override, message", [
    ("physics.viscosity.morris1997.nu=0.02", "Re = U L / nu = 50"),
    ("wall.blocks[1].sides=['+y', '-y']", "side '\\+y' alone"),
    ("wall.blocks[0].velocity=[0.1, 0.0]", "other than the lid at rest"),
    ("wall.blocks[0].upper=[0.9, 1.0]", "square cavity"),
])
def test_cavity_refuses_a_scene_it_cannot_judge(override, message):
    scene, terms = _scene("lid_driven_cavity_2d", override)
    with pytest.raises(ValueError, match=message):
        make_comparison(scene, terms)
