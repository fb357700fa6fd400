"""Generated Numba modules, named by the hash of their content.

Numba's disk cache keys a function by its source file's path and time stamp.  It
cannot cache a function that receives another jitted function as an argument
(the dispatcher's address is part of the type), and it does not notice edits to
the modules a cached function calls.  So a specialised sweep is rendered as
Python source, with the kernel and every other choice bound as module globals,
and written to a file whose name is the hash of that source *and* of the source
of every module it calls.  An edit anywhere gives a new file; an unchanged
choice reuses the file and with it Numba's cache from earlier runs.

The directory is ``$SPHMPI_CACHE_DIR/codegen`` (default ``~/.cache/sphmpi``).
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path
from types import ModuleType

import numba

__all__ = ["cache_dir", "load_module"]

_LOADED: dict[str, ModuleType] = {}


def cache_dir() -> Path:
    """Where generated modules (and Numba's cache of them) live."""
    root = os.environ.get("SPHMPI_CACHE_DIR") or Path.home() / ".cache" / "sphmpi"
    return Path(root) / "codegen"


def _digest(source: str, depends) -> str:
    h = hashlib.sha256(source.encode())
    h.update(numba.__version__.encode())
    h.update(sys.version.encode())
    for module in depends:
        h.update(Path(module.__file__).read_bytes())
    return h.hexdigest()[:20]


def load_module(stem: str, source: str, depends=()) -> ModuleType:
    """Import ``source`` as a module written to ``<cache_dir>/<stem>_<hash>.py``.

    Parameters
    ----------
    stem : readable part of the file name, e.g. ``interp_cubic_spline_2d``.
    source : the module's Python source.
    depends : modules whose functions ``source`` calls; their source enters the hash.
    """
    name = f"{stem}_{_digest(source, depends)}"
    if name in _LOADED:
        return _LOADED[name]
    directory = cache_dir()
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.py"
    if not path.exists():
        # Write, then link to the final name only if it is still absent:
        # concurrent processes never import a partial file, and a file that
        # exists keeps its time stamp (and so Numba's cache of it).
        fd, tmp = tempfile.mkstemp(dir=directory, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(source)
        try:
            os.link(tmp, path)
        except FileExistsError:
            pass
        finally:
            os.unlink(tmp)
    spec = importlib.util.spec_from_file_location(f"sphmpi._generated.{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    _LOADED[name] = module
    return module
