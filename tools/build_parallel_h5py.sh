#!/usr/bin/env bash
# Build (or reuse) a virtual environment in which h5py is built against parallel
# HDF5 (MPI-IO), so the collective `driver="mpio"` writer can run.
#
#   tools/build_parallel_h5py.sh               build or reuse, verify, print the venv path
#   tools/build_parallel_h5py.sh --print-path  print the venv path only (builds nothing)
#   tools/build_parallel_h5py.sh --rebuild     delete the venv and build it again
#
# Uses Debian's `libhdf5-mpich-dev` and `mpich` (installed with apt-get when missing),
# then builds mpi4py and h5py from source with the system `mpicc.mpich`, so mpi4py, h5py
# and HDF5 all use the same MPICH.  The project is installed editable with its test
# dependencies but WITHOUT the `mpich` extra (no PyPI MPICH in this venv).  Launch it with
# the system MPICH's mpiexec, which the script wraps as <venv>/bin/mpiexec.
#
# The venv lives outside the clone, keyed by the versions, so a machine builds it once:
#   ${SPHMPI_PARALLEL_VENV:-$HOME/.cache/sphmpi/venv-mpio-py<X.Y>-h5py<ver>-mpi4py<ver>}
# Progress goes to stderr; stdout gets only the venv path, as the last line:
#   VENV=$(tools/build_parallel_h5py.sh | tail -1)
#
# Environment: SPHMPI_PARALLEL_VENV (venv path), SPHMPI_PYTHON (base interpreter,
# default python3), SPHMPI_H5PY_VERSION (3.16.0), SPHMPI_MPI4PY_VERSION (4.1.2),
# SPHMPI_VERIFY_TIMEOUT (seconds for the 2-rank check, default 120).
set -euo pipefail

H5PY_VERSION=${SPHMPI_H5PY_VERSION:-3.16.0}
MPI4PY_VERSION=${SPHMPI_MPI4PY_VERSION:-4.1.2}
PYTHON=${SPHMPI_PYTHON:-python3}
VERIFY_TIMEOUT=${SPHMPI_VERIFY_TIMEOUT:-120}
APT_PACKAGES=(libhdf5-mpich-dev mpich)
REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd -P)
MARKER=.sphmpi-mpio-venv   # written once mpi4py + h5py are built and checked

log() { printf 'build_parallel_h5py: %s\n' "$*" >&2; }
die() { log "error: $*"; exit 1; }
run() { log "+ $*"; "$@" >&2; }   # show the command, keep stdout for the path

usage() { sed -n '2,22p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2; }

print_path=0
rebuild=0
for arg in "$@"; do
    case $arg in
        --print-path) print_path=1 ;;
        --rebuild) rebuild=1 ;;
        -h|--help) usage; exit 0 ;;
        *) usage; die "unknown argument: $arg" ;;
    esac
done

venv_path() {
    if [ -n "${SPHMPI_PARALLEL_VENV:-}" ]; then
        printf '%s\n' "$SPHMPI_PARALLEL_VENV"
        return
    fi
    command -v "$PYTHON" >/dev/null || die "no Python interpreter '$PYTHON' (set SPHMPI_PYTHON)"
    local pyver
    pyver=$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
    printf '%s\n' "$HOME/.cache/sphmpi/venv-mpio-py$pyver-h5py$H5PY_VERSION-mpi4py$MPI4PY_VERSION"
}

VENV=$(venv_path)
if [ "$print_path" = 1 ]; then
    printf '%s\n' "$VENV"
    exit 0
fi
PY="$VENV/bin/python"
START=$SECONDS

# --- system packages ------------------------------------------------------------------
dpkg_installed() {
    [ "$(dpkg-query -W -f='${Status}' "$1" 2>/dev/null || true)" = "install ok installed" ]
}

ensure_system_packages() {
    command -v dpkg-query >/dev/null \
        || die "not a Debian-like system: install parallel HDF5 and MPICH yourself and follow this script's steps"
    local missing=() pkg
    for pkg in "${APT_PACKAGES[@]}"; do
        dpkg_installed "$pkg" || missing+=("$pkg")
    done
    if [ ${#missing[@]} -eq 0 ]; then
        log "system packages present: ${APT_PACKAGES[*]}"
        return
    fi
    local sudo=()
    if [ "$(id -u)" -ne 0 ]; then
        command -v sudo >/dev/null \
            || die "missing ${missing[*]}, not root and no sudo: run 'apt-get install ${missing[*]}' as root"
        sudo=(sudo)
    fi
    log "installing missing system packages: ${missing[*]}"
    # Wait for another apt/dpkg run instead of failing on its lock.
    run "${sudo[@]}" apt-get -o DPkg::Lock::Timeout=600 update
    run "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive \
        apt-get -o DPkg::Lock::Timeout=600 install -y --no-install-recommends "${missing[@]}"
}

find_tools() {
    MPICC=$(command -v mpicc.mpich || true)
    MPIEXEC=$(command -v mpiexec.mpich || true)
    [ -n "$MPICC" ] || die "mpicc.mpich not found (package libmpich-dev)"
    [ -n "$MPIEXEC" ] || die "mpiexec.mpich not found (package mpich)"
    log "MPI compiler: $MPICC; launcher: $MPIEXEC"
}

# The HDF5_DIR h5py wants has include/hdf5.h and lib/libhdf5.so of the MPICH build:
# on Debian /usr/lib/<multiarch>/hdf5/mpich (include/ and lib/ there are symlinks).
# Found from the package's file list (any architecture), else from pkg-config.
find_hdf5_dir() {
    local candidates=() dir
    while IFS= read -r dir; do
        dir=${dir%/libhdf5.so}
        candidates+=("${dir%/lib}")
    done < <(dpkg -L libhdf5-mpich-dev 2>/dev/null | grep -E '/hdf5/mpich(/lib)?/libhdf5\.so$' || true)
    for dir in $(pkg-config --libs-only-L hdf5-mpich 2>/dev/null || true); do
        dir=${dir#-L}
        candidates+=("${dir%/lib}")
    done
    for dir in "${candidates[@]}"; do
        if [ -f "$dir/include/hdf5.h" ] && [ -e "$dir/lib/libhdf5.so" ]; then
            grep -q '^#define H5_HAVE_PARALLEL 1' "$dir/include/H5pubconf.h" 2>/dev/null \
                || die "$dir is not a parallel HDF5 build (no H5_HAVE_PARALLEL)"
            HDF5_DIR=$dir
            log "parallel HDF5: $HDF5_DIR"
            return
        fi
    done
    die "cannot find the MPICH HDF5 directory (tried: ${candidates[*]:-nothing}); is libhdf5-mpich-dev installed?"
}

# --- the venv ---------------------------------------------------------------------------
# mpi4py and h5py at the pinned versions, h5py built with MPI, and no PyPI MPICH.
core_ok() {
    [ -x "$PY" ] && [ -f "$VENV/$MARKER" ] || return 1
    "$PY" - "$H5PY_VERSION" "$MPI4PY_VERSION" <<'EOF' >&2 2>/dev/null
import sys, importlib.metadata as md
import h5py, mpi4py
from mpi4py import MPI
assert h5py.__version__ == sys.argv[1], h5py.__version__
assert mpi4py.__version__ == sys.argv[2], mpi4py.__version__
assert h5py.get_config().mpi
try:
    md.distribution("mpich")
except md.PackageNotFoundError:
    pass
else:
    raise SystemExit("the PyPI mpich wheel is installed")
EOF
}

check_base_python() {
    command -v "$PYTHON" >/dev/null || die "no Python interpreter '$PYTHON' (set SPHMPI_PYTHON)"
    "$PYTHON" - <<'EOF' || die "$PYTHON cannot build extensions (Debian: apt-get install python3-dev python3-venv)"
import os, sysconfig, venv, ensurepip
assert os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h"))
EOF
}

build_core() {
    if [ -e "$VENV" ]; then
        [ -f "$VENV/pyvenv.cfg" ] \
            || die "$VENV exists and is not a virtual environment; remove it or set SPHMPI_PARALLEL_VENV"
        log "removing the old or incomplete venv $VENV"
        rm -rf -- "$VENV"
    fi
    check_base_python
    local t0=$SECONDS
    log "building $VENV with $("$PYTHON" --version 2>&1) ($(command -v "$PYTHON"))"
    mkdir -p "$(dirname "$VENV")"
    run "$PYTHON" -m venv "$VENV"
    run "$PY" -m pip install --disable-pip-version-check -U pip "setuptools>=77" cython pkgconfig numpy
    # From source with the system MPICH's compiler; --no-cache-dir so a wheel cached from
    # a build against another MPI (or a serial HDF5) is never reused.
    log "building mpi4py $MPI4PY_VERSION from source (a few minutes)"
    local t1=$SECONDS
    run env MPICC="$MPICC" "$PY" -m pip install --disable-pip-version-check --no-cache-dir \
        --no-binary=mpi4py "mpi4py==$MPI4PY_VERSION"
    log "mpi4py built in $((SECONDS - t1)) s"
    log "building h5py $H5PY_VERSION from source against $HDF5_DIR (several minutes)"
    t1=$SECONDS
    run env CC="$MPICC" HDF5_MPI=ON HDF5_DIR="$HDF5_DIR" \
        "$PY" -m pip install --disable-pip-version-check --no-cache-dir \
        --no-binary=h5py --no-build-isolation "h5py==$H5PY_VERSION"
    log "h5py built in $((SECONDS - t1)) s"
    touch "$VENV/$MARKER"
    core_ok || { rm -f "$VENV/$MARKER"; die "the built venv fails its check (h5py without MPI?)"; }
    log "mpi4py and h5py built in $((SECONDS - t0)) s"
}

# The project, editable, with the test extra's requirements minus the `mpich` extra.  Run
# on every call: CI clones to new places, and the cached venv must import *this* clone.
ensure_project() {
    # Put the system MPICH's launcher beside the venv's python: sphmpi's find_mpiexec
    # looks there first, so it never picks another MPI's mpiexec from PATH (on Debian,
    # plain `mpiexec` may be Open MPI's).  A wrapper, not a symlink: Hydra looks for
    # hydra_pmi_proxy beside the path it was started as.
    rm -f "$VENV/bin/mpiexec"
    printf '#!/bin/sh\n# The MPICH that mpi4py and h5py here were built with (tools/build_parallel_h5py.sh).\nexec %s "$@"\n' \
        "$MPIEXEC" >"$VENV/bin/mpiexec"
    chmod +x "$VENV/bin/mpiexec"
    local where
    where=$("$PY" -c 'import os, sphmpi; print(os.path.realpath(sphmpi.__file__))' 2>/dev/null || true)
    if [ "${where#"$REPO/src/"}" != "$where" ]; then
        log "sphmpi already installed from $REPO"
        return
    fi
    log "installing the project from $REPO (editable, test requirements without 'mpich')"
    "$PY" -c 'import tomllib' 2>/dev/null || run "$PY" -m pip install -q tomli
    # The test extra expanded into plain requirements, following the project's own
    # extras (sphmpi[plot], ...) except 'mpich'; the project itself goes in with no extra.
    local reqs=()
    mapfile -t reqs < <("$PY" - "$REPO/pyproject.toml" <<'EOF'
import re, sys
try:
    import tomllib
except ImportError:
    import tomli as tomllib
with open(sys.argv[1], "rb") as f:
    project = tomllib.load(f)["project"]
name = project["name"]
extras = project.get("optional-dependencies", {})
self_ref = re.compile(rf"^\s*{re.escape(name)}\s*\[([^\]]*)\]\s*(;.*)?$", re.I)
out, seen = [], set()
def expand(extra):
    if extra in seen or extra == "mpich":
        return
    seen.add(extra)
    for req in extras.get(extra, []):
        m = self_ref.match(req)
        if m:
            for sub in m.group(1).split(","):
                expand(sub.strip())
        elif not re.match(r"^\s*mpich\b", req, re.I):
            out.append(req)
expand("test")
print("\n".join(dict.fromkeys(out)))
EOF
)
    [ ${#reqs[@]} -gt 0 ] || die "could not read the test requirements from $REPO/pyproject.toml"
    # Constraints keep the built mpi4py and h5py in place.
    printf 'h5py==%s\nmpi4py==%s\n' "$H5PY_VERSION" "$MPI4PY_VERSION" >"$VENV/constraints.txt"
    run "$PY" -m pip install --disable-pip-version-check -c "$VENV/constraints.txt" \
        -e "$REPO" "${reqs[@]}"
    core_ok || die "installing the project replaced mpi4py/h5py or pulled the PyPI mpich wheel"
}

# h5py.get_config().mpi, then a 2-rank collective write/read round trip with the system
# mpiexec, under a timeout so a hang fails.
verify() {
    local tmp rc=0
    tmp=$(mktemp -d)
    cat >"$tmp/roundtrip.py" <<'EOF'
import sys
import numpy as np
import h5py
import mpi4py
from mpi4py import MPI

comm = MPI.COMM_WORLD
rank, size = comm.Get_rank(), comm.Get_size()
if size != 2:
    raise SystemExit(f"expected 2 ranks, got {size}: mpiexec and mpi4py use different MPIs")
if not h5py.get_config().mpi:
    raise SystemExit("h5py is not built with MPI")
counts = [5, 3]                       # uneven on purpose
n = sum(counts)
start = sum(counts[:rank])
stop = start + counts[rank]
ids = np.arange(start, stop, dtype=np.int64)
x = np.column_stack([ids * 0.5, ids * -1.25]).astype(np.float64)
path = sys.argv[1]
with h5py.File(path, "w", driver="mpio", comm=comm) as f:
    f.attrs["ranks"] = size
    d_id = f.create_dataset("particles/fluid/id", (n,), dtype=np.int64)
    d_x = f.create_dataset("particles/fluid/x", (n, 2), dtype=np.float64)
    with d_id.collective:
        d_id[start:stop] = ids
    with d_x.collective:
        d_x[start:stop] = x
with h5py.File(path, "r", driver="mpio", comm=comm) as f:
    d_id, d_x = f["particles/fluid/id"], f["particles/fluid/x"]
    with d_id.collective:
        mine_id = d_id[start:stop]
    with d_x.collective:
        mine_x = d_x[start:stop]
    all_id = d_id[...]
    ok = (np.array_equal(mine_id, ids) and np.array_equal(mine_x, x)
          and np.array_equal(all_id, np.arange(n)) and f.attrs["ranks"] == size)
ok = comm.allreduce(bool(ok), op=MPI.LAND)
if rank == 0:
    lib = MPI.Get_library_version().splitlines()[0].strip()
    print(f"h5py {h5py.__version__}, HDF5 {h5py.version.hdf5_version}, "
          f"mpi4py {mpi4py.__version__}, {lib}")
    print(f"h5py.get_config().mpi = {h5py.get_config().mpi}")
    print(f"mpio round trip on {size} ranks ({counts} rows, collective write + read): "
          + ("OK" if ok else "MISMATCH"))
sys.exit(0 if ok else 1)
EOF
    log "verifying: h5py.get_config().mpi, then a 2-rank collective round trip"
    "$PY" -c 'import h5py; print("h5py.get_config().mpi =", h5py.get_config().mpi); assert h5py.get_config().mpi' >&2 \
        || rc=$?
    if [ "$rc" = 0 ]; then
        log "+ timeout $VERIFY_TIMEOUT $VENV/bin/mpiexec -n 2 $PY -m mpi4py $tmp/roundtrip.py $tmp/roundtrip.h5"
        timeout "$VERIFY_TIMEOUT" "$VENV/bin/mpiexec" -n 2 "$PY" -m mpi4py "$tmp/roundtrip.py" \
            "$tmp/roundtrip.h5" >&2 || rc=$?
    fi
    rm -rf -- "$tmp"
    if [ "$rc" != 0 ]; then
        [ "$rc" = 124 ] && log "the 2-rank round trip timed out after $VERIFY_TIMEOUT s"
        rm -f "$VENV/$MARKER"   # next run rebuilds
        die "verification failed (exit $rc); the venv will be rebuilt on the next run"
    fi
    "$PY" -c 'import sphmpi, os; from sphmpi.parallel.launch import find_mpiexec, mpi_flavour
print("sphmpi", sphmpi.__version__, "from", os.path.dirname(sphmpi.__file__))
print("sphmpi find_mpiexec():", find_mpiexec(), "(%s)" % mpi_flavour(find_mpiexec()))' >&2
}

# --- main -------------------------------------------------------------------------------
ensure_system_packages
find_tools
find_hdf5_dir

mkdir -p "$(dirname "$VENV")"
exec 9>"$VENV.lock"
if ! flock -n 9; then
    log "another build holds $VENV.lock; waiting"
    flock 9
fi

if [ "$rebuild" = 0 ] && core_ok; then
    log "reusing $VENV (mpi4py $MPI4PY_VERSION, h5py $H5PY_VERSION with MPI)"
else
    build_core
fi
ensure_project
verify
log "ready in $((SECONDS - START)) s: $VENV"
printf '%s\n' "$VENV"
