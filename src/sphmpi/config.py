"""Strict scene configuration: TOML tables parsed into frozen dataclasses.

A schema is a tree of frozen dataclasses whose fields are made by :func:`option`,
so every key carries its documentation, unit and limits.  :func:`parse` checks a
mapping and raises one :class:`ConfigError` listing every problem; :func:`load`
reads a TOML file and applies ``--set`` overrides; :func:`to_dict` and
:func:`dumps_toml` write the resolved scene back; :func:`document` renders the
Markdown reference, so the format's documentation cannot drift from the code.

Annotations: ``bool``, ``int``, ``float`` (an integer is converted; a boolean is
never a number), ``str``, ``Literal[...]``, ``tuple[T, ...]`` (an array, sized by
``length=``) or ``tuple[T, T]``, a dataclass (a table), ``tuple[D, ...]`` (an
array of tables), ``dict[str, T]`` (named entries, kept as a hashable
:class:`FrozenMap`) and ``X | None`` (default None).  ``dict[str, object]`` is
the escape hatch: the table is kept frozen but unchecked, for a later layer to
check with ``parse(Sub, value, prefix="path.to.table")``.  A ``ValueError`` from
a schema's ``__post_init__`` (a check across keys) becomes a problem of its table.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import functools
import inspect
import math
import operator
import re
import sys
import types
import typing
from collections.abc import Iterable, Mapping
from typing import Any, Literal, NamedTuple, TypeVar, Union

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["REQUIRED", "OVERRIDE_SOURCE", "ConfigError", "FrozenMap", "Problem", "check_schema",
           "document", "dumps_toml", "load", "option", "parse", "read", "to_dict"]

T = TypeVar("T")
OVERRIDE_SOURCE = "--set"  # source of the problems of malformed overrides
_META = "sphmpi.config"
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_NOUNS = {bool: "boolean", int: "integer", float: "float", str: "string"}
_MAPPINGS = (dict, Mapping)  # get_origin() of dict[...], typing.Dict[...], Mapping[...]
_BOUNDS = (("gt", ">", operator.gt), ("ge", ">=", operator.ge),
           ("lt", "<", operator.lt), ("le", "<=", operator.le))
_KINDS = ((bool, "bool"), (int, "int"), (float, "float"), (str, "str"),  # bool first: it is an int
          ((list, tuple), "array"), (Mapping, "table"))


class _Required:
    def __repr__(self):
        return "REQUIRED"


REQUIRED: Any = _Required()  # default of option() for a key that must be given
_INVALID = object()  # stands for a value that failed; never reaches a constructor


def option(default: Any = REQUIRED, *, doc: str, unit: str | None = None,
           choices: Iterable | None = None, gt=None, ge=None, lt=None, le=None,
           length: int | None = None) -> Any:
    """Declare one key of a scene table (a keyword-only ``dataclasses.field``).

    Parameters
    ----------
    default
        Value of an absent key; :data:`REQUIRED` makes the key mandatory.  Lists
        and dicts are frozen (tuple, :class:`FrozenMap`); a dataclass instance is
        copied for each object.  A table that is given is read on its own: keys
        it omits take the class defaults, not those of this instance.
    doc
        One-line description, shown for a missing key and by :func:`document`.
    unit
        Physical unit, for the documentation.
    choices, gt, ge, lt, le
        Allowed values and bounds (>, >=, <, <=) of a scalar or of each array element.
    length
        Number of values of a ``tuple[T, ...]`` array.
    """
    if not isinstance(doc, str) or not doc.strip():
        raise TypeError("option(): 'doc' must be a non-empty string")
    spec = dict(doc=doc.strip(), unit=unit, choices=None if choices is None else tuple(choices),
                gt=gt, ge=ge, lt=lt, le=le, length=length)
    kwargs: dict[str, Any] = {"kw_only": True, "metadata": {_META: spec}}
    if dataclasses.is_dataclass(default) and not isinstance(default, type):
        kwargs["default_factory"] = functools.partial(copy.deepcopy, default)
    elif default is not REQUIRED:
        kwargs["default"] = _freeze(default)
    return dataclasses.field(**kwargs)


class FrozenMap(Mapping):
    """Immutable, hashable mapping in insertion order; equal to any mapping with the same items."""

    __slots__ = ("_items",)

    def __init__(self, items: Mapping | Iterable = ()):
        self._items = dict(items)

    def __getitem__(self, key):
        return self._items[key]

    def __iter__(self):
        return iter(self._items)

    def __len__(self):
        return len(self._items)

    def __hash__(self):
        return hash(frozenset(self._items.items()))

    def __repr__(self):
        return f"FrozenMap({self._items!r})"


class Problem(NamedTuple):
    """One mistake: its ``source`` (file), dotted ``key`` ("" for the whole) and ``message``."""

    source: str
    key: str
    message: str

    def __str__(self):
        return f"{self.source}: {self.key + ': ' if self.key else ''}{self.message}"


class ConfigError(ValueError):
    """An invalid configuration: ``problems`` lists them all, ``str()`` shows one per line."""

    def __init__(self, problems: Iterable[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(map(str, self.problems)))

    def __reduce__(self):  # pickle (as MPI does) the problems, not the joined text
        return type(self), (self.problems,)


class _Key(NamedTuple):
    name: str
    type: Any  # the annotation without its "| None"
    optional: bool
    required: bool
    spec: dict
    field: dataclasses.Field


def _default(fld: dataclasses.Field):
    return fld.default if fld.default_factory is dataclasses.MISSING else fld.default_factory()


def _is_table(tp) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _is_free(args) -> bool:
    return args[1] is object or args[1] is Any


def _leaf(tp, where: str):
    """The scalar, Literal or dataclass annotation at the bottom of *tp*; TypeError if unknown."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp in _NOUNS or origin is Literal or _is_table(tp):
        return tp
    if origin is tuple and args and (args[-1] is not Ellipsis or len(args) == 2):
        leaves = {_leaf(a, where) for a in args if a is not Ellipsis}
        if len(leaves) == 1:
            return leaves.pop()
    if origin in _MAPPINGS and len(args) == 2 and args[0] is str:
        return object if _is_free(args) else _leaf(args[1], where)
    raise TypeError(f"{where}: unsupported type {tp!r}")


@functools.lru_cache(maxsize=None)
def _keys(cls) -> tuple[_Key, ...]:
    if not _is_table(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    if not cls.__dataclass_params__.frozen:
        raise TypeError(f"{cls.__qualname__} must be a frozen dataclass")
    try:
        hints = typing.get_type_hints(cls)
    except NameError as exc:
        raise TypeError(f"cannot resolve the annotations of {cls.__qualname__} ({exc}); "
                        "define schema classes at module level") from exc
    keys = []
    for fld in (f for f in dataclasses.fields(cls) if f.init):
        where, tp = f"{cls.__qualname__}.{fld.name}", hints[fld.name]
        spec = fld.metadata.get(_META)
        if spec is None:
            raise TypeError(f"{where} must be declared with option(..., doc=...)")
        optional = typing.get_origin(tp) in (Union, types.UnionType)
        if optional:
            rest = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(rest) != 1 or len(typing.get_args(tp)) != 2:
                raise TypeError(f"{where}: of unions only 'X | None' is supported, not {tp!r}")
            tp = rest[0]
        required = fld.default is fld.default_factory is dataclasses.MISSING
        if optional and (required or _default(fld) is not None):
            raise TypeError(f"{where}: an 'X | None' key must default to None")
        leaf = _leaf(tp, where)
        if any(spec[name] is not None for name, _, _ in _BOUNDS) and leaf not in (int, float):
            raise TypeError(f"{where}: bounds need an int or float type")
        if spec["choices"] is not None and leaf not in (int, float, str):
            raise TypeError(f"{where}: choices need an int, float or str type")
        if spec["length"] is not None and typing.get_args(tp)[-1:] != (Ellipsis,):
            raise TypeError(f"{where}: length= needs a tuple[T, ...] type")
        keys.append(_Key(fld.name, tp, optional, required, spec, fld))
    return tuple(keys)


def _tables(tp, path: str):
    """(dotted path, dataclass) of each table type directly below the annotation *tp*."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if _is_table(tp):
        yield path, tp
    elif origin is tuple:
        yield from _tables(args[0], path + "[]")
    elif origin in _MAPPINGS and not _is_free(args):
        yield from _tables(args[1], path + ".<name>")


def check_schema(cls: type) -> None:
    """Raise TypeError unless *cls* and all tables below it are frozen dataclasses of
    :func:`option` fields with supported annotations and fitting limits."""
    seen, todo = set(), [cls]
    while todo:
        table = todo.pop()
        if table not in seen:
            seen.add(table)
            todo.extend(sub for key in _keys(table) for _, sub in _tables(key.type, ""))


def _quote(text: str) -> str:
    escapes = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n",
               "\f": "\\f", "\r": "\\r"}
    return '"' + "".join(escapes.get(c) or (f"\\u{ord(c):04x}" if c < " " or c == "\x7f" else c)
                         for c in text) + '"'


def _join(prefix: str, name) -> str:
    """Dotted key *prefix*.*name*, quoting a name that is not a bare TOML key."""
    name = str(name) if _BARE_KEY.fullmatch(str(name)) else _quote(str(name))
    return f"{prefix}.{name}" if prefix else name


def _listing(values) -> str:
    return ", ".join(map(repr, values))


def _describe(value) -> str:
    kind = next((name for t, name in _KINDS if isinstance(value, t)), type(value).__name__)
    text = repr(value)
    return f"{kind} {text if len(text) <= 60 else text[:57] + '...'}"


class _Validator:
    def __init__(self, source: str, problems: list[Problem]):
        self.source, self.problems = source, problems

    def fail(self, key: str, message: str):
        self.problems.append(Problem(self.source, key, message))
        return _INVALID

    def table(self, cls, data: Mapping, key: str):
        keys, start = _keys(cls), len(self.problems)
        names = [k.name for k in keys]
        for name in (n for n in data if n not in names):
            close = difflib.get_close_matches(str(name), names, n=1)
            hint = f"did you mean {close[0]!r}?" if close else \
                f"allowed keys: {_listing(names) or 'none'}"
            self.fail(_join(key, name), f"unknown key {name!r}; {hint}")
        kwargs = {}
        for k in keys:
            if k.name not in data:
                if k.required:
                    self.fail(_join(key, k.name), f"required key is missing ({k.spec['doc']})")
            elif data[k.name] is None and k.optional:
                kwargs[k.name] = None
            else:
                kwargs[k.name] = self.value(k.type, k.spec, data[k.name], _join(key, k.name))
        if len(self.problems) > start:
            return _INVALID
        try:
            return cls(**kwargs)
        except ValueError as exc:  # a check across keys in __post_init__
            return self.fail(key, str(exc))

    def value(self, tp, spec: dict, value, key: str):
        origin, args = typing.get_origin(tp), typing.get_args(tp)
        if _is_table(tp) or origin in _MAPPINGS:
            if not isinstance(value, Mapping):
                return self.fail(key, f"expected a table, got {_describe(value)}")
            if _is_table(tp):
                return self.table(tp, value, key)
            if _is_free(args):
                return _freeze(value)
            items = {name: self.value(args[1], spec, v, _join(key, name))
                     for name, v in value.items()}
            return _INVALID if any(v is _INVALID for v in items.values()) else FrozenMap(items)
        if origin is tuple:
            if not isinstance(value, (list, tuple)):
                return self.fail(key, f"expected an array, got {_describe(value)}")
            length = spec["length"] if args[-1] is Ellipsis else len(args)
            wrong_length = length is not None and len(value) != length
            if wrong_length:
                self.fail(key, f"expected {length} value{'s' * (length != 1)}, got {len(value)}")
            kinds = [args[0]] * len(value) if args[-1] is Ellipsis else args
            inner = {**spec, "length": None}
            items = [self.value(t, inner, v, f"{key}[{i}]")
                     for i, (t, v) in enumerate(zip(kinds, value))]
            return _INVALID if wrong_length or any(v is _INVALID for v in items) else tuple(items)
        if origin is Literal:
            if any(type(value) is type(c) and value == c for c in args):
                return self.limit(spec, value, key)
            got = repr(value) if any(type(value) is type(c) for c in args) else _describe(value)
            return self.fail(key, f"must be one of {_listing(args)}, got {got}")
        if tp is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)  # users write 1 for 1.0
        if not isinstance(value, tp) or (isinstance(value, bool) and tp is not bool):
            article = "an" if _NOUNS[tp][0] in "aeiou" else "a"
            return self.fail(key, f"expected {article} {_NOUNS[tp]}, got {_describe(value)}")
        return self.limit(spec, value, key)

    def limit(self, spec: dict, value, key: str):
        messages = [f"must be one of {_listing(spec['choices'])}, got {value!r}"] \
            if spec["choices"] is not None and value not in spec["choices"] else []
        messages += [f"must be {symbol} {spec[name]!r}, got {value!r}"
                     for name, symbol, test in _BOUNDS
                     if spec[name] is not None and not test(value, spec[name])]
        for message in messages:
            self.fail(key, message)
        return _INVALID if messages else value


def parse(cls: type[T], data: Mapping[str, Any], *, source: str = "<scene>", prefix: str = "",
          overrides: Iterable[str] = ()) -> T:
    """Check *data* against the schema *cls* and build the frozen instance.

    Parameters
    ----------
    cls
        Frozen dataclass whose fields are made by :func:`option`.
    data
        The table, e.g. parsed TOML; it is not modified.
    source
        Origin (file name) shown in every problem.
    prefix
        Dotted path of *data* inside a larger document, put before every key.
    overrides
        ``dotted.key=value`` strings applied first, as by :func:`load`.

    Raises
    ------
    ConfigError
        Listing every problem found, not only the first.
    """
    check_schema(cls)
    if not isinstance(data, Mapping):
        raise ConfigError([Problem(source, prefix, f"expected a table, got {_describe(data)}")])
    problems: list[Problem] = []
    if overrides:
        data, problems = _apply_overrides(data, overrides)
    result = _Validator(source, problems).table(cls, data, prefix)
    if problems:
        raise ConfigError(problems)
    return result


_SEGMENT = re.compile(r'\s*(?:([A-Za-z0-9_-]+)|"([^"\\]*)")\s*((?:\[\s*\d+\s*\]\s*)*)')


def _read_override(text: str):
    """``(steps, value)`` of one ``KEY=VALUE`` override, or a :class:`Problem` if malformed.

    The key ``a.b[0]."c d"`` gives the steps ``['a', 'b', 0, 'c d']``.
    """
    key, sep, raw = text.partition("=")
    steps: list[str | int] = []
    pos, done = 0, False
    while sep and not done and (match := _SEGMENT.match(key, pos)) is not None:
        steps.append(match[1] if match[1] is not None else match[2])
        steps += [int(i) for i in re.findall(r"\d+", match[3])]
        done = match.end() == len(key)
        if not done and key[match.end()] != ".":
            break
        pos = match.end() + 1
    if not done:
        return Problem(OVERRIDE_SOURCE, "", f"malformed override {text!r}; "
                       "expected KEY=VALUE, e.g. physics.viscosity.alpha=0.1")
    try:
        parsed = tomllib.loads("v = " + raw)
    except tomllib.TOMLDecodeError:
        parsed = {}
    # Not one TOML value: a bare string, so that name=my run needs no quotes.
    return steps, parsed["v"] if len(parsed) == 1 else raw.strip()


def _assign(data: dict, steps: list[str | int], value) -> str | None:
    """Put *value* at *steps* in *data*, creating missing tables; the error message or None."""
    node, path = data, ""
    for i, step in enumerate(steps):
        last = i + 1 == len(steps)
        if isinstance(step, int):
            if not isinstance(node, list):
                return f"'{path}' is not an array"
            if step >= len(node):
                return f"'{path}' has {len(node)} entries, no index {step}"
            here = f"{path}[{step}]"
        elif not isinstance(node, dict):
            return f"'{path}' is not a table"
        else:
            here = _join(path, step)
            if not last and step not in node:
                node[step] = [] if isinstance(steps[i + 1], int) else {}
        if last:
            node[step] = value
        else:
            node, path = node[step], here
    return None


def _apply_overrides(data: Mapping, overrides: Iterable[str]) -> tuple[dict, list[Problem]]:
    data, problems = _thaw(data), []
    for text in overrides:
        read = _read_override(text)
        error = read if isinstance(read, Problem) else _assign(data, *read)
        if error:
            problems.append(Problem(OVERRIDE_SOURCE, text.partition("=")[0].strip(), error)
                            if isinstance(error, str) else error)
    return data, problems


def read(path, *, overrides: Iterable[str] = ()) -> dict[str, Any]:
    """The TOML file *path* as a plain dict, with the ``--set`` *overrides* applied.

    Overrides are ``dotted.key=value`` strings applied in order: the value is read
    as a TOML value, else as a bare string; keys may index arrays
    (``particles[0].spacing=0.01``), and missing tables are created.

    Raises
    ------
    ConfigError
        For an unreadable file, a TOML syntax error and malformed overrides.
    """
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        message = f"cannot read the scene file: {exc.strerror or exc}"
    except UnicodeDecodeError as exc:
        message = f"not a UTF-8 text file ({exc.reason} at byte {exc.start})"
    except tomllib.TOMLDecodeError as exc:
        message = f"invalid TOML: {exc}"
    else:
        data, problems = _apply_overrides(data, overrides)
        if problems:
            raise ConfigError(problems)
        return data
    malformed = [p for p in map(_read_override, overrides) if isinstance(p, Problem)]
    raise ConfigError([Problem(str(path), "", message), *malformed])


def load(cls: type[T], path, *, overrides: Iterable[str] = ()) -> T:
    """Read the TOML file *path* (see :func:`read`) into the schema *cls* (see :func:`parse`).

    Raises
    ------
    ConfigError
        For an unreadable file, a TOML syntax error, malformed overrides and
        every invalid value, naming *path* as the source.
    """
    return parse(cls, read(path, overrides=overrides), source=str(path))


def _freeze(value):
    if isinstance(value, Mapping):
        return FrozenMap({k: _freeze(v) for k, v in value.items()})
    return tuple(map(_freeze, value)) if isinstance(value, (list, tuple)) else value


def _thaw(value):
    """Plain dicts and lists, without None values (TOML has no null)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value) if f.init}
    if isinstance(value, Mapping):
        return {k: _thaw(v) for k, v in value.items() if v is not None}
    return list(map(_thaw, value)) if isinstance(value, (list, tuple)) else value


def to_dict(instance) -> dict[str, Any]:
    """The scene *instance* as plain, TOML-compatible dicts and lists, None values left out."""
    if not dataclasses.is_dataclass(instance) or isinstance(instance, type):
        raise TypeError(f"to_dict() needs a dataclass instance, got {type(instance).__name__}")
    return _thaw(instance)


def _inline(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else "inf" if value > 0 else "-inf"
    if isinstance(value, (int, float)):
        return repr(value)  # the shortest text that reads back to the same float
    if isinstance(value, str):
        return _quote(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(map(_inline, value)) + "]"
    if isinstance(value, Mapping):
        pairs = (f"{_join('', k)} = {_inline(v)}" for k, v in value.items() if v is not None)
        return "{" + ", ".join(pairs) + "}"
    if hasattr(value, "isoformat"):  # the dates and times tomllib returns
        return value.isoformat()
    raise TypeError(f"cannot write {type(value).__name__} {value!r} as TOML")


def _write_table(table: Mapping, path: str, lines: list[str], element: bool) -> None:
    def is_tables(v):
        return isinstance(v, Mapping) or (isinstance(v, (list, tuple)) and v and
                                          all(isinstance(x, Mapping) for x in v))
    plain = [(k, v) for k, v in table.items() if v is not None and not is_tables(v)]
    nested = [(k, v) for k, v in table.items() if is_tables(v)]
    if element or (path and (plain or not nested)):  # else [a] is implied by [a.b]
        lines += ([""] if lines else []) + [f"[[{path}]]" if element else f"[{path}]"]
    lines += [f"{_join('', k)} = {_inline(v)}" for k, v in plain]
    for k, v in nested:
        for sub in [v] if isinstance(v, Mapping) else v:
            _write_table(sub, _join(path, k), lines, not isinstance(v, Mapping))


def dumps_toml(data: Mapping[str, Any]) -> str:
    """Write *data* (as from :func:`to_dict`) as TOML: in each table the values, then its
    sub-tables ``[a.b]`` and arrays of tables ``[[a.c]]``; floats at full precision."""
    lines: list[str] = []
    _write_table(data, "", lines, False)
    return "\n".join(lines) + "\n" if lines else ""


def _type_name(tp, length=None) -> str:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is Literal:
        return _NOUNS.get(type(args[0]), "value")
    if origin is tuple:
        count = length if args[-1] is Ellipsis else len(args)
        return f"array of {'' if count is None else f'{count} '}{_type_name(args[0])}s"
    if origin in _MAPPINGS:
        return "table (free-form)" if _is_free(args) else f"table of {_type_name(args[1])}s"
    return _NOUNS.get(tp, "table")


def _default_text(key: _Key) -> str:
    if key.required:
        return "**required**"
    value = _default(key.field)
    if value is None:
        return "*unset*"
    try:
        if dataclasses.is_dataclass(value) and type(value)() == value:
            return "*(defaults below)*"
    except (TypeError, ValueError):  # the table has required keys of its own
        pass
    return f"`{_inline(_thaw(value))}`"


def _allowed_text(key: _Key) -> str:
    leaf = _leaf(key.type, key.name)
    literal = typing.get_origin(leaf) is Literal
    values = typing.get_args(leaf) if literal else key.spec["choices"] or ()
    parts = [", ".join(f"`{_inline(v)}`" for v in values)] if values else []
    return ", ".join(parts + [f"{symbol} {key.spec[name]!r}" for name, symbol, _ in _BOUNDS
                              if key.spec[name] is not None])


def _document_table(cls, path: str, lines: list[str]) -> None:
    if path:
        lines += [f"## `{path}`", ""]
        if path.endswith("[]"):
            lines += [f"An array of tables: each `[[{path[:-2]}]]` entry takes these keys.", ""]
        elif path.endswith(".<name>"):
            lines += [f"Named tables: `[{path}]`, one per name.", ""]
    if cls.__doc__ and not cls.__doc__.startswith(cls.__name__ + "("):  # not the made-up one
        lines += [inspect.cleandoc(cls.__doc__).split("\n\n")[0].replace("\n", " "), ""]
    lines += ["| Key | Type | Default | Unit | Allowed | Description |", "|---" * 6 + "|"]
    children = []
    for key in _keys(cls):
        dotted = f"{path}.{key.name}" if path else key.name
        kind = _type_name(key.type, key.spec["length"]) + (", optional" if key.optional else "")
        cells = (f"`{dotted}`", kind, _default_text(key), key.spec["unit"] or "",
                 _allowed_text(key), key.spec["doc"])
        cells = (c.replace("|", "\\|").replace("\n", " ") for c in cells)
        lines.append("| " + " | ".join(cells) + " |")
        children += _tables(key.type, dotted)
    lines.append("")
    for child_path, child in children:
        _document_table(child, child_path, lines)


def document(cls: type, *, title: str | None = None) -> str:
    """Markdown reference of the schema *cls*: a section per table, a row per key with its
    dotted path (``particles[].spacing``, ``materials.<name>.density``), type, default,
    unit, allowed values or range and description."""
    check_schema(cls)
    lines = [f"# {title or cls.__name__}", ""]
    _document_table(cls, "", lines)
    return "\n".join(lines).rstrip() + "\n"
