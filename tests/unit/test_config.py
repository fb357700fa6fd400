"""Strict scene configuration: validation messages, overrides, TOML round trip, docs."""
from __future__ import annotations

import copy
import dataclasses
import pickle
import sys
from dataclasses import dataclass
from typing import Literal

import pytest

from sphmpi.config import (REQUIRED, ConfigError, FrozenMap, Problem, check_schema, document,
                           dumps_toml, load, option, parse, to_dict)

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib


# --- an example schema, shaped like a scene --------------------------------

@dataclass(frozen=True)
class Viscosity:
    """Artificial viscosity of Monaghan type."""

    alpha: float = option(0.01, doc="Linear coefficient", ge=0)
    beta: float = option(0.0, doc="Quadratic coefficient", ge=0, le=10)


@dataclass(frozen=True)
class Physics:
    gamma: float = option(7.0, doc="Tait exponent", gt=1)
    gravity: tuple[float, float] = option((0.0, -9.81), doc="Body acceleration", unit="m/s^2")
    viscosity: Viscosity = option(Viscosity(), doc="Artificial viscosity")


@dataclass(frozen=True)
class Domain:
    lower: tuple[float, ...] = option(doc="Lower corner", unit="m", length=2)
    upper: tuple[float, ...] = option(doc="Upper corner", unit="m", length=2)
    periodic: tuple[bool, ...] = option([False, False], doc="Periodic axes", length=2)


@dataclass(frozen=True)
class Block:
    spacing: float = option(doc="Particle spacing", unit="m", gt=0)
    lower: tuple[float, ...] = option(doc="Lower corner of the block", length=2)
    material: str = option("water", doc="Name of a [materials] entry")
    tags: tuple[str, ...] = option((), doc="Free labels")


@dataclass(frozen=True)
class Material:
    density: float = option(doc="Rest density", unit="kg/m^3", gt=0)
    sound_speed: float | None = option(None, doc="Speed of sound", unit="m/s", gt=0)


@dataclass(frozen=True)
class Scene:
    """A test scene."""

    name: str = option(doc="Name of the run")
    dt: float = option(doc="Time step", unit="s", gt=0)
    steps: int = option(100, doc="Number of steps", ge=1)
    integrator: Literal["kdk", "pc"] = option("kdk", doc="Time integrator")
    kernel: str = option("wendland_c2", doc="Smoothing kernel",
                         choices=("cubic_spline", "wendland_c2"))
    verbose: bool = option(False, doc="Print progress")
    end_time: float | None = option(None, doc="Stop time instead of a step count", unit="s", gt=0)
    physics: Physics = option(Physics(), doc="Physical model")
    domain: Domain = option(doc="Simulation box")
    particles: tuple[Block, ...] = option(doc="Blocks of fluid particles")
    materials: dict[str, Material] = option({}, doc="Materials by name")
    solver: dict[str, object] = option({}, doc="Solver options, checked by the solver itself")


SCENE_TOML = """\
name = "dam break"
dt = 1e-4
steps = 20

[domain]
lower = [0, 0]
upper = [1.5, 1.0]

[[particles]]
spacing = 0.02
lower = [0.0, 0.0]

[[particles]]
spacing = 0.01
lower = [1.0, 0.0]
material = "oil"
tags = ["light"]

[materials.water]
density = 1000.0
sound_speed = 40.0

[materials.oil]
density = 900

[solver]
tolerance = 1e-6
stages = [{name = "a"}, {name = "b"}]
"""


def scene_data():
    return tomllib.loads(SCENE_TOML)


def problems_of(data, **kwargs):
    with pytest.raises(ConfigError) as info:
        parse(Scene, data, source="scene.toml", **kwargs)
    return info.value.problems


def only_problem(data, **kwargs):
    problems = problems_of(data, **kwargs)
    assert len(problems) == 1, problems
    return problems[0]


# --- valid input ----------------------------------------------------------

def test_valid_scene_parses_with_defaults():
    scene = parse(Scene, scene_data())
    expected = Scene(
        name="dam break", dt=1e-4, steps=20,
        domain=Domain(lower=(0.0, 0.0), upper=(1.5, 1.0)),
        particles=(Block(spacing=0.02, lower=(0.0, 0.0)),
                   Block(spacing=0.01, lower=(1.0, 0.0), material="oil", tags=("light",))),
        materials={"water": Material(density=1000.0, sound_speed=40.0),
                   "oil": Material(density=900.0)},
        solver={"tolerance": 1e-6, "stages": ({"name": "a"}, {"name": "b"})},
    )
    assert scene == expected
    assert scene.integrator == "kdk" and scene.kernel == "wendland_c2" and scene.verbose is False
    assert scene.end_time is None
    assert scene.physics == Physics() and scene.physics.viscosity.alpha == 0.01
    assert scene.physics.gravity == (0.0, -9.81)
    assert scene.domain.periodic == (False, False)
    assert list(scene.materials) == ["water", "oil"]  # file order is kept
    assert isinstance(scene.materials, FrozenMap)
    assert scene.materials["oil"].sound_speed is None


def test_int_is_accepted_as_float_and_converted():
    scene = parse(Scene, scene_data())
    assert type(scene.domain.lower[0]) is float
    assert type(scene.materials["oil"].density) is float
    data = scene_data()
    data["dt"] = 1
    assert type(parse(Scene, data).dt) is float


def test_instances_are_frozen_and_hashable():
    scene = parse(Scene, scene_data())
    with pytest.raises(dataclasses.FrozenInstanceError):
        scene.dt = 1.0
    with pytest.raises(TypeError):
        scene.materials["new"] = Material(density=1.0)
    with pytest.raises(TypeError):
        scene.solver["stages"][0]["name"] = "c"
    assert hash(scene) == hash(parse(Scene, scene_data()))
    assert len({scene, parse(Scene, scene_data())}) == 1


def test_input_is_not_modified():
    data = scene_data()
    before = copy.deepcopy(data)
    parse(Scene, data, overrides=["physics.viscosity.alpha=0.5", "particles[0].spacing=0.5"])
    assert data == before


def test_mutable_defaults_are_safe():
    assert Domain(lower=(0, 0), upper=(1, 1)).periodic == (False, False)  # the list became a tuple
    a = Scene(name="a", dt=1.0, domain=None, particles=())
    b = Scene(name="b", dt=1.0, domain=None, particles=())
    assert a.physics == b.physics and a.physics is not b.physics
    assert a.materials == {} and isinstance(a.materials, FrozenMap)


# --- one message per kind of mistake ----------------------------------------

def set_key(data, path, value):
    node = data
    for step in path[:-1]:
        node = node.setdefault(step, {}) if isinstance(step, str) else node[step]
    node[path[-1]] = value


def drop_key(data, path):
    node = data
    for step in path[:-1]:
        node = node[step]
    del node[path[-1]]


@pytest.mark.parametrize("path, value, key, message", [
    (("dt",), "abc", "dt", "expected a float, got str 'abc'"),
    (("dt",), True, "dt", "expected a float, got bool True"),
    (("steps",), True, "steps", "expected an integer, got bool True"),
    (("steps",), 2.5, "steps", "expected an integer, got float 2.5"),
    (("name",), 3, "name", "expected a string, got int 3"),
    (("verbose",), 1, "verbose", "expected a boolean, got int 1"),
    (("dt",), -1.0, "dt", "must be > 0, got -1.0"),
    (("steps",), 0, "steps", "must be >= 1, got 0"),
    (("integrator",), "rk4", "integrator", "must be one of 'kdk', 'pc', got 'rk4'"),
    (("integrator",), 4, "integrator", "must be one of 'kdk', 'pc', got int 4"),
    (("kernel",), "spiky", "kernel", "must be one of 'cubic_spline', 'wendland_c2', got 'spiky'"),
    (("end_time",), 0.0, "end_time", "must be > 0, got 0.0"),
    (("physics",), 3, "physics", "expected a table, got int 3"),
    (("physics", "gravity"), [0.0, 1.0, 2.0], "physics.gravity", "expected 2 values, got 3"),
    (("physics", "viscosity", "alpha"), -1, "physics.viscosity.alpha", "must be >= 0, got -1.0"),
    (("physics", "viscosity", "beta"), 11.0, "physics.viscosity.beta", "must be <= 10, got 11.0"),
    (("domain", "lower"), [0.0, 0.0, 0.0], "domain.lower", "expected 2 values, got 3"),
    (("domain", "lower"), 0.0, "domain.lower", "expected an array, got float 0.0"),
    (("domain", "upper"), "1,1", "domain.upper", "expected an array, got str '1,1'"),
    (("domain", "periodic"), [True, 1], "domain.periodic[1]", "expected a boolean, got int 1"),
    (("particles",), 5, "particles", "expected an array, got int 5"),
    (("particles", 1), 5, "particles[1]", "expected a table, got int 5"),
    (("particles", 1, "spacing"), 0, "particles[1].spacing", "must be > 0, got 0.0"),
    (("particles", 0, "lower"), ["a", 0.0], "particles[0].lower[0]",
     "expected a float, got str 'a'"),
    (("particles", 1, "tags"), ["x", 2], "particles[1].tags[1]", "expected a string, got int 2"),
    (("materials", "oil", "density"), -900, "materials.oil.density", "must be > 0, got -900.0"),
    (("materials", "heavy oil"), {"density": "x"}, 'materials."heavy oil".density',
     "expected a float, got str 'x'"),
    (("materials", "water", "sound_speed"), "fast", "materials.water.sound_speed",
     "expected a float, got str 'fast'"),
    (("materials",), [1], "materials", "expected a table, got array [1]"),
    (("solver",), 1, "solver", "expected a table, got int 1"),
])
def test_wrong_value_gives_dotted_key_and_message(path, value, key, message):
    data = scene_data()
    set_key(data, path, value)
    assert only_problem(data) == Problem("scene.toml", key, message)


@pytest.mark.parametrize("path, key, message", [
    (("dt",), "dt", "required key is missing (Time step)"),
    (("domain", "lower"), "domain.lower", "required key is missing (Lower corner)"),
    (("particles", 1, "spacing"), "particles[1].spacing",
     "required key is missing (Particle spacing)"),
    (("materials", "oil", "density"), "materials.oil.density",
     "required key is missing (Rest density)"),
])
def test_missing_required_key(path, key, message):
    data = scene_data()
    drop_key(data, path)
    assert only_problem(data) == Problem("scene.toml", key, message)


@pytest.mark.parametrize("path, key, message", [
    (("physics", "viscosty"), "physics.viscosty",
     "unknown key 'viscosty'; did you mean 'viscosity'?"),
    (("stpes",), "stpes", "unknown key 'stpes'; did you mean 'steps'?"),
    (("particles", 0, "spacnig"), "particles[0].spacnig",
     "unknown key 'spacnig'; did you mean 'spacing'?"),
    (("physics", "viscosity", "xyz"), "physics.viscosity.xyz",
     "unknown key 'xyz'; allowed keys: 'alpha', 'beta'"),
    (("materials", "oil", "colour"), "materials.oil.colour",
     "unknown key 'colour'; allowed keys: 'density', 'sound_speed'"),
])
def test_unknown_key(path, key, message):
    data = scene_data()
    set_key(data, path, 1.0)
    assert only_problem(data) == Problem("scene.toml", key, message)


def test_unknown_key_in_free_table_is_passed_through():
    data = scene_data()
    data["solver"]["anything"] = {"goes": [1, 2]}
    assert parse(Scene, data).solver["anything"] == {"goes": (1, 2)}


def test_all_problems_are_reported_at_once():
    data = scene_data()
    data["dt"] = "abc"
    data["integrator"] = "rk4"
    data["verbosee"] = True
    del data["domain"]["upper"]
    data["particles"][0]["spacing"] = -1
    data["materials"]["oil"]["density"] = "heavy"
    error = pytest.raises(ConfigError, parse, Scene, data, source="scene.toml").value
    assert [p.key for p in error.problems] == [
        "verbosee", "dt", "integrator", "domain.upper", "particles[0].spacing",
        "materials.oil.density"]
    lines = str(error).splitlines()
    assert len(lines) == 6
    assert lines[0] == "scene.toml: verbosee: unknown key 'verbosee'; did you mean 'verbose'?"
    assert lines[1] == "scene.toml: dt: expected a float, got str 'abc'"
    assert lines[3] == "scene.toml: domain.upper: required key is missing (Upper corner)"


def test_every_missing_key_of_an_empty_file():
    problems = problems_of({})
    assert [p.key for p in problems] == ["name", "dt", "domain", "particles"]


def test_not_a_table():
    assert only_problem([1]) == Problem("scene.toml", "", "expected a table, got array [1]")


def test_post_init_value_error_becomes_a_problem():
    data = {"lo": 2.0, "hi": 1.0}
    with pytest.raises(ConfigError) as info:
        parse(Interval, {"range": data}, source="s")
    assert info.value.problems == [Problem("s", "range", "lo must not exceed hi")]


@dataclass(frozen=True)
class Range:
    lo: float = option(doc="Lower end")
    hi: float = option(doc="Upper end")

    def __post_init__(self):
        if self.lo > self.hi:
            raise ValueError("lo must not exceed hi")


@dataclass(frozen=True)
class Interval:
    range: Range = option(doc="The range")


def test_prefix_names_the_table_inside_a_larger_document():
    with pytest.raises(ConfigError) as info:
        parse(Material, {"density": 0}, source="s", prefix="solver.fluid")
    assert info.value.problems == [Problem("s", "solver.fluid.density", "must be > 0, got 0.0")]


def test_config_error_pickles():
    error = pytest.raises(ConfigError, parse, Scene, {}).value
    clone = pickle.loads(pickle.dumps(error))
    assert clone.problems == error.problems and str(clone) == str(error)


# --- overrides ----------------------------------------------------------------

@pytest.mark.parametrize("override, check", [
    ("dt=0.002", lambda s: s.dt == 0.002),
    ("steps = 7", lambda s: s.steps == 7),
    ("verbose=true", lambda s: s.verbose is True),
    ('name="a b"', lambda s: s.name == "a b"),
    ("name=plain words", lambda s: s.name == "plain words"),
    ("integrator=pc", lambda s: s.integrator == "pc"),
    ("domain.periodic=[true, true]", lambda s: s.domain.periodic == (True, True)),
    ("domain.upper[1]=2", lambda s: s.domain.upper == (1.5, 2.0)),
    ("physics.viscosity.alpha=0.1", lambda s: s.physics.viscosity == Viscosity(alpha=0.1)),
    ("particles[1].spacing=0.005", lambda s: s.particles[1].spacing == 0.005),
    ('materials.oil.sound_speed=30', lambda s: s.materials["oil"].sound_speed == 30.0),
    ("materials.glycerol.density=1260",
     lambda s: s.materials["glycerol"] == Material(density=1260.0)),
    ('materials."heavy oil".density=950', lambda s: s.materials["heavy oil"].density == 950.0),
    ("solver.tolerance=1e-9", lambda s: s.solver["tolerance"] == 1e-9),
    ("particles=[{spacing = 0.1, lower = [0, 0]}]",
     lambda s: s.particles == (Block(spacing=0.1, lower=(0, 0)),)),
])
def test_override(override, check):
    assert check(parse(Scene, scene_data(), overrides=[override]))


def test_overrides_apply_in_order_and_create_missing_tables():
    data = scene_data()
    assert "physics" not in data
    scene = parse(Scene, data, overrides=["dt=1", "dt=2", "physics.viscosity.beta=0.5"])
    assert scene.dt == 2.0 and scene.physics.viscosity == Viscosity(beta=0.5)


def test_override_of_unknown_key_reports_like_the_file():
    from_override = only_problem(scene_data(), overrides=["physics.viscosty.alpha=0.1"])
    data = scene_data()
    data["physics"] = {"viscosty": {"alpha": 0.1}}
    assert from_override == only_problem(data)
    assert from_override == Problem("scene.toml", "physics.viscosty",
                                    "unknown key 'viscosty'; did you mean 'viscosity'?")


def test_override_with_wrong_value_is_validated():
    assert only_problem(scene_data(), overrides=["dt=fast"]) == \
        Problem("scene.toml", "dt", "expected a float, got str 'fast'")


HINT = "; expected KEY=VALUE, e.g. physics.viscosity.alpha=0.1"


@pytest.mark.parametrize("override, key, message", [
    ("dt", "", "malformed override 'dt'" + HINT),
    ("=1", "", "malformed override '=1'" + HINT),
    ("a..b=1", "", "malformed override 'a..b=1'" + HINT),
    ("physics.=1", "", "malformed override 'physics.=1'" + HINT),
    ("dt x=1", "", "malformed override 'dt x=1'" + HINT),
    ("dt.x=1", "dt.x", "'dt' is not a table"),
    ("name[0]=1", "name[0]", "'name' is not an array"),
    ("particles[5].spacing=1", "particles[5].spacing", "'particles' has 2 entries, no index 5"),
    ("particles[0].tags[0]=x", "particles[0].tags[0]",
     "'particles[0].tags' has 0 entries, no index 0"),
])
def test_malformed_override(override, key, message):
    problems = problems_of(scene_data(), overrides=[override])
    assert problems == [Problem("--set", key, message)]


def test_malformed_overrides_are_reported_with_validation_problems():
    data = scene_data()
    data["dt"] = -1
    problems = problems_of(data, overrides=["oops", "steps=0"])
    assert problems == [Problem("--set", "", "malformed override 'oops'" + HINT),
                        Problem("scene.toml", "dt", "must be > 0, got -1.0"),
                        Problem("scene.toml", "steps", "must be >= 1, got 0")]


# --- files ----------------------------------------------------------------------

def test_load_file_with_overrides(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE_TOML)
    assert load(Scene, path) == parse(Scene, scene_data())
    assert load(Scene, path, overrides=["steps=5"]).steps == 5
    error = pytest.raises(ConfigError, load, Scene, path, overrides=["steps=0"]).value
    assert error.problems == [Problem(str(path), "steps", "must be >= 1, got 0")]


def test_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    error = pytest.raises(ConfigError, load, Scene, path, overrides=["x", "dt=1"]).value
    assert error.problems[0].source == str(path)
    assert "No such file" in error.problems[0].message
    assert error.problems[1].message.startswith("malformed override 'x'")
    assert len(error.problems) == 2
    assert str(path) in str(error)


def test_toml_syntax_error(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\ndt = \n')
    error = pytest.raises(ConfigError, load, Scene, path).value
    (problem,) = error.problems
    assert problem.source == str(path) and problem.key == ""
    assert problem.message.startswith("invalid TOML: ") and "line 2" in problem.message
    assert str(error).startswith(f"{path}: invalid TOML: ")


def test_file_that_is_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "café"\n'.encode("latin-1"))
    (problem,) = pytest.raises(ConfigError, load, Scene, path).value.problems
    assert problem.message.startswith("not a UTF-8 text file")


# --- writing back ------------------------------------------------------------

def test_to_dict_is_plain_and_omits_none():
    d = to_dict(parse(Scene, scene_data()))
    assert "end_time" not in d and "sound_speed" not in d["materials"]["oil"]
    assert d["physics"]["viscosity"] == {"alpha": 0.01, "beta": 0.0}
    assert d["domain"]["periodic"] == [False, False]
    assert type(d["materials"]) is dict and type(d["particles"]) is list
    assert d["solver"]["stages"] == [{"name": "a"}, {"name": "b"}]


def test_round_trip_through_toml():
    data = scene_data()
    data.update(end_time=1 / 3, verbose=True, integrator="pc",
                name='quote " back\\slash\nnew\tline é ∂ \x01 \x7f')
    data["materials"]["a.b c"] = {"density": 1e-300}
    data["physics"] = {"gravity": [0.1, -1e20], "viscosity": {"alpha": 0.1 + 0.2}}
    data["solver"].update(nested={"deep": {"x": [[1, 2], [3]]}}, empty=[], blocks=[{"k": {"v": 1}}])
    scene = parse(Scene, data)
    text = dumps_toml(to_dict(scene))
    assert parse(Scene, tomllib.loads(text)) == scene
    assert tomllib.loads(text) == to_dict(scene)


def test_round_trip_of_defaults_only():
    domain = {"lower": [0, 0], "upper": [1, 1]}
    scene = parse(Scene, {"name": "n", "dt": 1, "domain": domain, "particles": []})
    assert parse(Scene, tomllib.loads(dumps_toml(to_dict(scene)))) == scene


def test_dumps_toml_layout():
    text = dumps_toml({"a": 1, "t": {"x": 1.5, "u": {"y": "s"}}, "arr": [{"k": True}, {"k": False}],
                       "only": {"sub": {"z": [1, 2]}}, "e": {}, "b": [1.0, float("inf")]})
    assert text == (
        'a = 1\nb = [1.0, inf]\n\n[t]\nx = 1.5\n\n[t.u]\ny = "s"\n'
        '\n[[arr]]\nk = true\n\n[[arr]]\nk = false\n'
        '\n[only.sub]\nz = [1, 2]\n\n[e]\n')
    assert tomllib.loads(text)["e"] == {}


# --- documentation -------------------------------------------------------------

def test_document_lists_every_key_with_default():
    text = document(Scene, title="Scene format")
    assert text.startswith("# Scene format\n\nA test scene.\n")
    rows = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line.startswith("| `")}
    expected = {
        "name": "**required**", "dt": "**required**", "steps": "`100`", "integrator": '`"kdk"`',
        "kernel": '`"wendland_c2"`', "verbose": "`false`", "end_time": "*unset*",
        "physics": "*(defaults below)*", "domain": "**required**", "particles": "**required**",
        "materials": "`{}`", "solver": "`{}`",
        "physics.gamma": "`7.0`", "physics.gravity": "`[0.0, -9.81]`",
        "physics.viscosity": "*(defaults below)*",
        "physics.viscosity.alpha": "`0.01`", "physics.viscosity.beta": "`0.0`",
        "domain.lower": "**required**", "domain.upper": "**required**",
        "domain.periodic": "`[false, false]`",
        "particles[].spacing": "**required**", "particles[].lower": "**required**",
        "particles[].material": '`"water"`', "particles[].tags": "`[]`",
        "materials.<name>.density": "**required**", "materials.<name>.sound_speed": "*unset*",
    }
    assert set(rows) == {f"`{k}`" for k in expected}
    for key, default in expected.items():
        assert f" | {default} | " in rows[f"`{key}`"], (key, rows[f"`{key}`"])
    for heading in ("## `physics`", "## `physics.viscosity`", "## `domain`", "## `particles[]`",
                    "## `materials.<name>`"):
        assert heading + "\n" in text


def test_document_shows_type_unit_limits_and_doc():
    text = document(Scene)
    assert text.startswith("# Scene\n")
    row = next(line for line in text.splitlines() if line.startswith("| `dt`"))
    assert row == "| `dt` | float | **required** | s | > 0 | Time step |"
    assert '| `integrator` | string | `"kdk"` |  | `"kdk"`, `"pc"` | Time integrator |' in text
    assert "| `domain.lower` | array of 2 floats | **required** | m |  | Lower corner |" in text
    assert ("| `physics.viscosity.beta` | float | `0.0` |  | >= 0, <= 10 | Quadratic coefficient |"
            in text)
    assert "| `end_time` | float, optional | *unset* | s | > 0 |" in text
    assert "| `materials` | table of tables |" in text
    assert "| `solver` | table (free-form) |" in text
    assert "| `particles` | array of tables |" in text
    assert "Artificial viscosity of Monaghan type." in text


# --- schema mistakes are programming errors (TypeError) -----------------------

@dataclass(frozen=True)
class NoOption:
    x: int = 1


@dataclass
class NotFrozen:
    x: int = option(1, doc="x")


@dataclass(frozen=True)
class BadType:
    x: list[int] = option(doc="x")


@dataclass(frozen=True)
class BadBounds:
    x: str = option("a", doc="x", gt=0)


@dataclass(frozen=True)
class RequiredOptional:
    x: int | None = option(doc="x")


@dataclass(frozen=True)
class BadUnion:
    x: int | str = option(1, doc="x")


@dataclass(frozen=True)
class BadLength:
    x: int = option(1, doc="x", length=2)


@dataclass(frozen=True)
class NestsABadOne:
    inner: tuple[BadType, ...] = option((), doc="inner")


@pytest.mark.parametrize("cls, text", [
    (NoOption, "must be declared with option"), (NotFrozen, "must be a frozen dataclass"),
    (BadType, "unsupported type"), (BadBounds, "bounds need"),
    (RequiredOptional, "must default to None"), (BadUnion, "unions"), (BadLength, "length= needs"),
    (NestsABadOne, "BadType.x: unsupported type"),
    (int, "is not a dataclass"),
])
def test_schema_mistakes(cls, text):
    with pytest.raises(TypeError, match=text):
        check_schema(cls)
    with pytest.raises(TypeError, match=text):
        parse(cls, {})


def test_option_needs_doc():
    with pytest.raises(TypeError):
        option(1)
    with pytest.raises(TypeError, match="doc"):
        option(1, doc=" ")
    assert repr(REQUIRED) == "REQUIRED"


def test_example_schema_is_valid():
    check_schema(Scene)
