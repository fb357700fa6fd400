"""Published measurements and benchmark tables shipped with the package.

Each data set is a CSV file in ``sphmpi/reference/data/``: ``#`` lines giving
the source and the scaling, then one header row of column names, then the
values.  :func:`load` reads one by its file stem; :func:`available` lists them.

Data sets (see each file's ``source`` for the full citation and geometry):

``ghia_re100_u``, ``ghia_re1000_u`` (columns ``y``, ``u``) and
``ghia_re100_v``, ``ghia_re1000_v`` (``x``, ``v``)
    Lid-driven cavity centreline velocities, Ghia, Ghia & Shin (1982),
    scaled by the lid speed on the unit square.
``martin_moyce_front`` (``case_a_inch``, ``T``, ``Z``)
    2-D dam-break surge front, Martin & Moyce (1952), H = 2a; two column
    widths a = 1.125 and 2.25 inch, told apart by ``case_a_inch``.
``koshizuka_oka_front`` (``series``, ``T``, ``Z``)
    Dam-break surge front, Koshizuka & Oka (1996): ``series`` 0 is the
    experiment, 1 their MPS result.
``buchner_2d_dambreak_pressure`` (``T``, ``P``)
    2-D dam-break pressure at 0.2 H on the downstream wall, Buchner (2002);
    unsorted scatter as digitised.
``kleefsman_spheric2_pressure_P1``, ``kleefsman_spheric2_pressure_P3`` (``T``, ``P``)
    3-D dam break against a box, Kleefsman et al. (2005), SPHERIC test 2.
``lobovsky_pressure`` (``probe``, ``T``, ``P``)
    3-D dam-break wall pressures, Lobovsky et al. (2014), probes 1, 3 and 4.

Scaling conventions (they differ between the two kinds of set):

* pressure sets: T = t sqrt(g / H) and P = p / (rho g H), H the column height;
* surge-front sets: T = t sqrt(2 g / a) and Z = z / a, a the initial column
  width, z the front's distance from the back wall (Z(0) = 1).

The two front experiments differ by up to about 9 % at T >= 2.5, so a
simulation should be judged against their spread, not against either alone.
"""
from __future__ import annotations

import io
from dataclasses import dataclass
from importlib import resources

import numpy as np


@dataclass(frozen=True)
class ReferenceData:
    """One loaded data set.

    Attributes
    ----------
    name : str
        File stem, as passed to :func:`load`.
    columns : dict of str to numpy.ndarray
        Column name to values, in file order: float arrays, or string arrays
        for a column that is not entirely numeric.
    source : str
        The file's ``#`` lines (without the leading ``#``), joined by newlines.
    """

    name: str
    columns: dict
    source: str

    def __getitem__(self, column):
        return self.columns[column]

    def select(self, column, value):
        """Rows whose ``column`` equals ``value``, as a new :class:`ReferenceData`.

        For example ``load("lobovsky_pressure").select("probe", 1)``.
        """
        mask = self.columns[column] == value
        if not mask.any():
            raise ValueError(
                f"no row of {self.name!r} has {column} == {value!r}; "
                f"values are {sorted(set(self.columns[column].tolist()))}"
            )
        kept = {key: values[mask] for key, values in self.columns.items()}
        return ReferenceData(name=self.name, columns=kept, source=self.source)


def available():
    """Sorted stems of the data sets that :func:`load` accepts."""
    return sorted(
        entry.name[: -len(".csv")]
        for entry in _data_directory().iterdir()
        if entry.name.endswith(".csv")
    )


def load(name):
    """Read the data set with file stem ``name``.

    Parameters
    ----------
    name : str
        For example ``"martin_moyce_front"``; see :func:`available`.

    Returns
    -------
    ReferenceData

    Raises
    ------
    ValueError
        If ``name`` is not a known data set (the message lists the known ones).
    """
    known = available()
    if name not in known:
        raise ValueError(f"unknown reference data set {name!r}; known: {', '.join(known)}")
    text = (_data_directory() / f"{name}.csv").read_text(encoding="utf-8")
    comments = []
    table = []
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("#"):
            comments.append(stripped[1:].strip())
        elif stripped:
            table.append(stripped)
    if not table:
        raise ValueError(f"reference data set {name!r} has no header row")
    header = [column.strip() for column in table[0].split(",")]
    cells = np.loadtxt(
        io.StringIO("\n".join(table[1:])), dtype=str, delimiter=",", ndmin=2, comments=None
    )
    if cells.shape[1] != len(header):
        raise ValueError(
            f"reference data set {name!r}: {cells.shape[1]} values per row "
            f"but {len(header)} column names"
        )
    columns = {column: _as_numbers(np.char.strip(cells[:, j])) for j, column in enumerate(header)}
    return ReferenceData(name=name, columns=columns, source="\n".join(comments))


def _as_numbers(strings):
    """The column as floats when every cell parses, else unchanged strings."""
    try:
        return strings.astype(float)
    except ValueError:
        return strings


def _data_directory():
    # Resolved through the package so it works from a wheel and from an
    # editable install alike.
    return resources.files("sphmpi.reference") / "data"
