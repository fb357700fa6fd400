"""sphmpi: distributed-memory Smoothed Particle Hydrodynamics.

Submodules are imported on demand, so a program pays only for what it uses:
:mod:`sphmpi.kernels` (smoothing kernels), :mod:`sphmpi.cells` (cell list),
:mod:`sphmpi.interpolation` (SPH interpolation of fields, gradients, Laplacians),
:mod:`sphmpi.reference` (analytic solutions and experimental data),
:mod:`sphmpi.diagnostics` (error norms).
"""
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("sphmpi")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0+unknown"
