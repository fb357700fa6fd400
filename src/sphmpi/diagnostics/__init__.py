"""Post-processing diagnostics: error norms against reference solutions and data.

Submodules: ``norms`` (L1/L2/Linf error norms, interpolation of reference series).
"""
