"""Scene texts shared by the tests: a periodic unit square holding a Taylor-Green vortex."""


def periodic_square(name, physics, *, dx=0.1, top="", t_end=0.1, tail=""):
    """TOML of a 2-D periodic unit-square scene with the given ``[physics...]`` tables.

    ``top`` goes before the first table (e.g. ``reference = ...``), ``tail`` after
    the time table (e.g. an ``[output]`` table).
    """
    return f"""\
name = "{name}"
dimension = 2
dx = {dx}
{top}
[domain]
lower = [0.0, 0.0]
upper = [1.0, 1.0]
periodic = [0, 1]

[fluid]
boxes = [{{ lower = [0.0, 0.0], upper = [1.0, 1.0] }}]
initial = "taylor_green"

{physics}

[time]
t_end = {t_end}
{tail}"""


INVISCID_PHYSICS = """\
[physics.eos.linear]
rho0 = 1.0
c0 = 10.0

[physics.density.summation]

[physics.pressure.symmetric]"""
