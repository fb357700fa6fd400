"""The solver layer end to end, in subprocesses: lazy imports, the compiled cache, the run card.

Two short runs of a Taylor-Green scene (dx = 0.1, 100 particles, 3 steps, compared with
the analytic decay) share one fresh ``SPHMPI_CACHE_DIR``; the second changes a run-time
constant only.  The scene is written here so that edits to ``cases/`` cannot change it.
"""
import json
import math
import os
import subprocess
import sys

import pytest

from sphmpi.scene import load_scene

from scenes import INVISCID_PHYSICS, periodic_square

SCENE = periodic_square("taylor_green_small", INVISCID_PHYSICS + """

[physics.viscosity.morris1997]
nu = 0.01""", dx=0.05, top='reference = "taylor_green"\n\n[kernel]\nname = "quintic_spline"\nh_over_dx = 1.0\n',
    t_end=2.0, tail="\n[output]\ninterval = 0.5\n")
STEPS = 3
BASE = ["dx=0.1"]
CHANGED = ["dx=0.1", "physics.eos.linear.c0=12"]

# Runs sphmpi.cli.main in a fresh interpreter, then reports what that process imported and,
# for every cache-enabled dispatcher of the generated modules, its disk-cache hits and misses.
PROBE = r"""
import json, sys
from sphmpi import cli
status = cli.main(sys.argv[1:])
stats = {}
for name, module in list(sys.modules.items()):
    if not name.startswith("sphmpi._generated."):
        continue
    for attr, fn in vars(module).items():
        st = getattr(fn, "stats", None)
        if st is None or st.cache_path is None or not fn.signatures:
            continue
        stats[f"{name}.{attr}"] = [sum(st.cache_hits.values()), sum(st.cache_misses.values())]
mods = sorted(m for m in sys.modules if m.startswith("sphmpi.physics."))
print("PROBE " + json.dumps({"status": status, "modules": mods, "stats": stats}))
"""


def probe_run(out, cache, overrides):
    args = ["run", str(out.parent / "scene.toml"), "--out", str(out), "--max-steps", str(STEPS), "--quiet"]
    for o in overrides:
        args += ["--set", o]
    env = {**os.environ, "SPHMPI_CACHE_DIR": str(cache)}
    proc = subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True,
                          env=env, cwd=out.parent, timeout=300)
    assert proc.returncode == 0, proc.stderr
    line, = [ln for ln in proc.stdout.splitlines() if ln.startswith("PROBE ")]
    return json.loads(line[len("PROBE "):])


def cache_files(cache):
    """Every file of the cache dir with its size and modification time (ns)."""
    return {str(p.relative_to(cache)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(cache.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("solver_layer")
    (root / "scene.toml").write_text(SCENE)
    cache = root / "cache"
    first = probe_run(root / "first", cache, BASE)
    files_after_first = cache_files(cache)
    second = probe_run(root / "second", cache, CHANGED)
    return {"root": root, "cache": cache, "first": first, "second": second,
            "files_after_first": files_after_first, "files_after_second": cache_files(cache)}


def test_runs_succeed(runs):
    assert runs["first"]["status"] == 0 and runs["second"]["status"] == 0


def test_unused_term_modules_are_never_imported(runs):
    modules = set(runs["first"]["modules"])
    used = {"sphmpi.physics.eos.linear", "sphmpi.physics.density.summation",
            "sphmpi.physics.pressure.symmetric", "sphmpi.physics.viscosity.morris1997"}
    unused = {"sphmpi.physics.viscosity.monaghan1992", "sphmpi.physics.boundary.adami2012",
              "sphmpi.physics.body_force.gravity", "sphmpi.physics.eos.tait",
              "sphmpi.physics.density.continuity",
              "sphmpi.physics.density_diffusion.molteni2009"}
    assert used <= modules
    assert not unused & modules, sorted(unused & modules)


def test_second_run_with_changed_parameter_compiles_nothing(runs):
    """A changed constant reuses the generated module and Numba's cache of it.

    Primary check: Numba counts, per dispatcher, signatures loaded from the disk
    cache (``stats.cache_hits``) and compiled (``stats.cache_misses``).  The
    first run must compile every generated stage (misses > 0, proving the cache
    dir was fresh); the second must load every one of them (hits > 0, misses 0).
    Secondary: the second run adds no file to the cache dir (no new
    ``plan_*.py``) and rewrites none (sizes and mtimes of the ``.nbi`` index
    and ``.nbc`` data files unchanged); Numba writes both when it compiles.
    """
    first, second = runs["first"]["stats"], runs["second"]["stats"]
    assert first, "no generated dispatcher found"
    assert set(first) == set(second), "the second run loaded a different generated module"
    stages = {name.rsplit(".", 1)[1] for name in first}
    assert {"density", "eos", "forces"} <= stages
    for name, (hits, misses) in first.items():
        assert misses > 0, f"{name}: the first run did not compile (cache dir not fresh?)"
    for name, (hits, misses) in second.items():
        assert misses == 0 and hits > 0, f"{name}: {misses} compiled, {hits} from the cache"
    plans = [f for f in runs["files_after_first"] if f.startswith("codegen/plan_")
             and f.endswith(".py")]
    assert len(plans) == 1, plans
    assert any(f.endswith(".nbi") for f in runs["files_after_first"])
    assert runs["files_after_second"] == runs["files_after_first"]


def card(runs):
    return json.loads((runs["root"] / "first" / "run.json").read_text())


def test_run_card_has_the_required_keys(runs):
    c = card(runs)
    for key in ("n_particles", "steps", "wall_time_s", "particle_steps_per_s", "phases",
                "errors", "conservation"):
        assert key in c, key
    assert c["steps"] == STEPS
    assert c["n_particles"] == {"fluid": 100}
    assert "failure" not in c
    for key in ("wall_time_s", "particle_steps_per_s"):
        assert isinstance(c[key], float) and math.isfinite(c[key]) and c[key] >= 0.0
    assert {"density", "eos", "forces", "neighbour_search", "halo"} <= set(c["phases"])
    # per phase: min, mean and max over the ranks (one here)
    assert all(0.0 <= v["min"] <= v["mean"] <= v["max"] for v in c["phases"].values())
    assert c["ranks"] == 1 and c["halo_fraction"] > 0.0  # periodic images are halo too
    assert {"L1", "L2", "Linf"} <= set(c["errors"]["velocity"])
    assert "mass_drift" in c["conservation"] and len(c["conservation"]["momentum"]) == 2
    rss = c["peak_rss_bytes"]
    assert 0 < rss["to_loop_end"] <= rss["with_final_output"]


def test_final_snapshot_is_at_the_last_step(runs):
    from sphmpi.io.snapshot import read_snapshot

    snap = read_snapshot(card(runs)["final_snapshot"])
    assert snap.meta["step"] == STEPS
    assert len(snap.sets["fluid"]["id"]) == 100


@pytest.mark.parametrize("which, overrides", [("first", BASE), ("second", CHANGED)])
def test_resolved_scene_parses_back_to_the_same_scene(runs, which, overrides):
    resolved = load_scene(runs["root"] / which / "scene.toml")
    assert resolved == load_scene(runs["root"] / "scene.toml", overrides=overrides)
    eos = next(t for t in resolved[1] if t.family == "eos")
    assert eos.params.c0 == (12.0 if which == "second" else 10.0)
    assert resolved[0].dx == 0.1
