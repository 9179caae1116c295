"""What ``optnano.simulate`` reads from files, kept while the file is unchanged.

A Monte-Carlo or a sweep calls :func:`optnano.simulate.simulate` thousands of times with the
same paths; reading and building the stage from a problem file each time (YAML, the plant,
its sampling, the stability check) costs a hundred times the simulation.  Each object read from
a path is kept under (kind, real path, modification time, size): an edited file is read again.
A bundled problem's name is resolved to its file first.
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any, Callable, TypeVar

__all__ = ["by_file", "put", "clear", "TABLE_KIND"]

#: the kind of a table of named columns as read back from its file (a simulation's CSV:
#: :meth:`optnano.simulate.result.SimResult.to_csv`, :func:`optnano.report.rundir.read_columns`)
TABLE_KIND = "columns"

T = TypeVar("T")
#: entries kept (a run's report reads back its ~30 simulation files: :func:`put`)
_MAX = 64
_CACHE: "OrderedDict[tuple[Any, ...], Any]" = OrderedDict()
#: the cache is shared by the threads of ``optnano run`` (the simulations and the MPC's runs
#: read the same trajectory files); a file is read outside the lock
_LOCK = threading.Lock()


def _key(kind: str, path: str | os.PathLike[str]) -> tuple[Any, ...] | None:
    p = Path(path)
    if not p.is_file():
        from optnano.problem import bundled_problem_path

        bundled = bundled_problem_path(str(path))
        if bundled is None:
            return None  # the loader names what is wrong
        p = bundled
    try:
        st = p.stat()
        return (kind, os.path.realpath(p), st.st_mtime_ns, st.st_size)
    except OSError:
        return None


def put(kind: str, path: str | os.PathLike[str], value: Any) -> None:
    """Keep ``value`` as what reading ``path`` (as ``kind``) gives, while the file is unchanged:
    a writer that knows what its file reads back as (e.g. a simulation's table)."""
    key = _key(kind, path)
    if key is None:
        return
    with _LOCK:
        _CACHE[key] = value
        _CACHE.move_to_end(key)
        while len(_CACHE) > _MAX:
            _CACHE.popitem(last=False)


def by_file(kind: str, path: str | os.PathLike[str], load: Callable[[], T]) -> T:
    """``load()``'s result for ``path``, kept while the file is unchanged (``kind`` tells the
    readers of one file apart)."""
    key = _key(kind, path)
    if key is None:
        return load()
    with _LOCK:
        if key in _CACHE:
            _CACHE.move_to_end(key)
            return _CACHE[key]  # type: ignore[no-any-return]
    value = load()
    with _LOCK:
        _CACHE[key] = value
        while len(_CACHE) > _MAX:
            _CACHE.popitem(last=False)
    return value


def clear() -> None:
    """Forget everything kept."""
    with _LOCK:
        _CACHE.clear()
