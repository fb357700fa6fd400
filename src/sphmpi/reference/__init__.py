"""Reference solutions and reference data for validating the solver.

Submodules (import the one you need; nothing is imported here):

``channel``
    Start-up plane Poiseuille and Couette flow (Morris, Fox & Zhu 1997).
``taylor_green``
    Decaying 2-D Taylor-Green vortex on a periodic square.
``hydrostatic``
    Hydrostatic pressure column and the inverted Tait equation of state.
``experiments``
    Loader for the published measurements and benchmark tables in ``data/``.
"""
