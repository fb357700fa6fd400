"""Every shipped case runs a few steps end to end (their full accuracy runs are tools)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from sphmpi.io import read_snapshot
from sphmpi.io.snapshot import list_snapshots

ROOT = Path(__file__).resolve().parents[2]
RUNS = [  # (case, overrides that keep the smoke run small)
    ("hydrostatic_tank_2d", ["dx=0.025"]),
    ("dam_break_2d", ["dx=0.0073"]),
    ("dam_break_2d", ["dx=0.0073", "integrator.scheme=pc", "physics.transport.xsph.eps=0.5"]),
    ("dam_break_3d", ["dx=0.0243333333333333"]),
    ("taylor_green_2d", ["dx=0.05"]),
]


@pytest.mark.parametrize("case, overrides", RUNS, ids=[" ".join([c, *o]) for c, o in RUNS])
def test_case_runs_and_reports_its_error(case, overrides, tmp_path):
    out = tmp_path / case
    cmd = [sys.executable, "-m", "sphmpi", "run", str(ROOT / "cases" / f"{case}.toml"),
           "--out", str(out), "--max-steps", "5", "--quiet"]
    for override in overrides:
        cmd += ["--set", override]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "wall time" in done.stdout
    card = json.loads((out / "run.json").read_text())
    assert card["steps"] == 5 and card["errors"]["reference"]
    snapshots = list_snapshots(out / "snapshots")
    last = read_snapshot(snapshots[-1], sort_by_id=True)
    assert last.meta["step"] == 5
    for field in ("id", "x", "v", "rho", "p"):
        assert field in last.sets["fluid"]
    if "wall" in card["n_particles"]:
        assert "wall" in last.sets
    assert (out / "scene.toml").exists()
