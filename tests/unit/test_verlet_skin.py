"""A neighbour list with a Verlet skin: the run it reuses is the run it replaces.

The extra pairs of a skin lie past the support, where every kernel is exactly
zero, so the rates are those of a list rebuilt every step up to the rounding
of the sums' changed grouping.  Each shipped case (periodic images, walls, the
predictor-corrector with its saved positions, a moving lid) runs with a skin
that rebuilds a few times and with one that rebuilds at most once, against the
same run without skin.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sphmpi import kernels
from sphmpi.io import read_snapshot
from sphmpi.io.snapshot import list_snapshots
from sphmpi.neighbours import largest_move

ROOT = Path(__file__).resolve().parents[2]
STEPS = 40
RUNS = [  # (case, overrides that keep it small, a skin that rebuilds within STEPS)
    ("dam_break_2d", ["dx=0.0073"], 0.01),
    ("dam_break_2d", ["dx=0.0073", "integrator.scheme=pc", "physics.transport.xsph.eps=0.5"],
     0.01),
    ("dam_break_3d", ["dx=0.0243333333333333"], 0.005),
    ("taylor_green_2d", ["dx=0.05"], 0.05),
    ("taylor_green_2d", ["dx=0.05", "integrator.scheme=pc"], 0.05),
    ("lid_driven_cavity_2d", [], 0.05),
]
STATE = '["x", "v", "rho", "p", "m", "a", "nbrs"]'


def run(tmp_path, case, overrides, skin):
    out = tmp_path / f"skin-{skin}"
    cmd = [sys.executable, "-m", "sphmpi", "run", str(ROOT / "cases" / f"{case}.toml"),
           "--out", str(out), "--max-steps", str(STEPS), "--quiet",
           "--set", f"output.fields={STATE}", "--set", f"neighbours.skin={skin}"]
    for override in overrides:
        cmd += ["--set", override]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    card = json.loads((out / "run.json").read_text())
    final = read_snapshot(list_snapshots(out / "snapshots")[-1], sort_by_id=True)
    return card["phase_calls"]["neighbour_search"], final


@pytest.mark.parametrize("case, overrides, skin", RUNS,
                         ids=[" ".join([c, *o]) for c, o, _ in RUNS])
def test_a_reused_list_gives_the_run_of_a_list_rebuilt_every_step(case, overrides, skin,
                                                                  tmp_path):
    builds, exact = run(tmp_path, case, overrides, 0.0)
    assert builds == STEPS + 1                         # every evaluation, and the first
    for s, reused in ((skin, lambda b: 2 < b < STEPS // 2), (0.5, lambda b: b <= 2)):
        builds, got = run(tmp_path, case, overrides, s)
        assert reused(builds), f"skin {s}: {builds} builds in {STEPS} steps"
        for set_name, fields in exact.sets.items():
            for field, want in fields.items():
                have = got.sets[set_name][field]
                if field in ("id", "nbrs"):   # the skin's pairs are not neighbours
                    assert np.array_equal(have, want), f"skin {s}: {set_name}.{field}"
                    continue
                scale = max(np.abs(want).max(), 1e-300)
                assert np.abs(have - want).max() <= 1e-9 * scale, f"skin {s}: {set_name}.{field}"


@pytest.mark.parametrize("name", kernels.names())
def test_every_kernel_is_exactly_zero_past_its_support(name):
    """What lets a skin's extra pairs add nothing."""
    for dim in (1, 2, 3):
        try:
            k = kernels.get(name, dim)
        except ValueError:
            continue
        q = k.support * np.linspace(1.0, 2.0, 101)
        assert not np.any(k.f(q)) and not np.any(k.df(q)), f"{name} {dim}-D"


def test_largest_move_is_the_largest_displacement_of_the_listed_particles():
    rng = np.random.default_rng(3)
    x_build = rng.random((50, 3))
    x = x_build.copy()
    x[7] += [0.3, 0.0, 0.4]      # 0.5: the largest of those listed
    x[9] += [2.0, 0.0, 0.0]      # not listed
    x[11] += [0.1, 0.1, 0.1]
    listed = np.array([1, 7, 11, 30])
    assert largest_move(listed, x, x_build) == pytest.approx(0.25)
    assert largest_move(np.zeros(0, dtype=np.int64), x, x_build) == 0.0
