"""Atomic file output: a temporary file in the target's folder, then a rename.

A write that fails leaves no new file behind and an existing file exactly as it was.

The target is where the path leads: a symbolic link is written through (the file it points
to is replaced, the link stays a link; a dangling link creates its target).  A character
device or a FIFO (``/dev/null``, ``/dev/stdout``, a pipe) cannot be replaced by a rename: it is
written directly (no atomicity there, nor any need: it keeps no earlier content).  Block
devices and sockets are refused.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path
from typing import Sequence

from optnano.errors import InputError

__all__ = ["atomic_write", "atomic_write_all", "check_writable"]


def _target(p: Path) -> Path:
    """The file a write to ``p`` lands in: ``p``, or the end of its chain of symbolic links."""
    return Path(os.path.realpath(p)) if p.is_symlink() else p


def _special(t: Path) -> int | None:
    """The ``st_mode`` of ``t`` if it exists and is not a regular file or a folder."""
    try:
        mode = os.stat(t).st_mode
    except OSError:
        return None
    return None if stat.S_ISREG(mode) or stat.S_ISDIR(mode) else mode


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Check, before any work, that ``path`` can be written.

    Parameters
    ----------
    path : path-like
        The output file.

    Returns
    -------
    Path
        The path, resolved.

    Raises
    ------
    InputError
        If the folder does not exist, is not writable, or ``path`` is a folder, a block
        device, a socket or ``-`` (which would make a file named ``-``).
    """
    if str(path) == "-":
        raise InputError("-o -: optnano writes its outputs to files; to stream one to standard "
                         "output give -o /dev/stdout (a file literally named '-': -o ./-).")
    p = Path(path)
    mode = _special(p)
    if mode is not None:
        if not (stat.S_ISCHR(mode) or stat.S_ISFIFO(mode)):
            kind = "a block device" if stat.S_ISBLK(mode) else "a socket or special file"
            raise InputError(f"{p}: is {kind}; expected a file path for the output.")
        if not os.access(p, os.W_OK):
            raise InputError(f"{p}: the device or pipe is not writable.")
        return p
    t = _target(p)
    folder = t.parent if str(t.parent) else Path(".")
    if p.is_dir():
        raise InputError(f"{p}: is a folder; expected a file path for the output.")
    if not folder.is_dir():
        raise InputError(f"{p}: the folder {folder} does not exist; create it or choose another path.")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{p}: the folder {folder} is not writable.")
    if p.exists() and not os.access(p, os.W_OK):
        raise InputError(f"{p}: the existing file is not writable.")
    return p


def atomic_write(path: str | os.PathLike[str], data: str | bytes) -> Path:
    """Write ``data`` to ``path`` atomically.

    Parameters
    ----------
    path : path-like
        Destination file.
    data : str or bytes
        Content; ``str`` is written as UTF-8.

    Returns
    -------
    Path
        The destination as given (a link stays a link; its target holds ``data``).

    Raises
    ------
    InputError
        If the destination cannot be written; nothing is left behind.
    """
    return atomic_write_all([(path, data)])[0]


def atomic_write_all(items: Sequence[tuple[str | os.PathLike[str], str | bytes]]) -> list[Path]:
    """Write each ``(path, data)`` of ``items`` atomically, as :func:`atomic_write` does, with
    the flushes to disk done together: every file written to its temporary first, then all of
    them synced at once (the file system commits them in one go instead of one after the
    other: 45 files of a run, 0.18 s one by one on a busy disk), then each renamed into place.

    A failure before the renames leaves nothing behind; a rename that fails leaves the files
    renamed before it in place (each one whole) and no temporary file.

    Raises
    ------
    InputError
        If a destination cannot be written.
    """
    staged: list[tuple[Path, Path, Path] | Path] = []  # (given, temporary, target) or written
    try:
        for path, data in items:
            staged.append(_stage(path, data))
        pending = [x for x in staged if isinstance(x, tuple)]
        _sync_all([(given, tmp) for given, tmp, _ in pending])
        while pending:
            given, tmp, t = pending[0]
            _commit(given, tmp, t)
            pending.pop(0)
    except BaseException:  # e.g. Ctrl-C mid-write: no temporary file is left behind
        for x in staged:
            if isinstance(x, tuple) and x[1].exists():
                try:
                    os.unlink(x[1])
                except OSError:
                    pass
        raise
    return [x[0] if isinstance(x, tuple) else x for x in staged]


def _stage(path: str | os.PathLike[str], data: str | bytes) -> tuple[Path, Path, Path] | Path:
    """``data`` written into a temporary file beside the target (not yet synced): (the path as
    given, the temporary, the target); a device or FIFO is written directly (its path)."""
    p = check_writable(path)
    payload = data.encode("utf-8") if isinstance(data, str) else data
    if _special(p) is not None:  # a character device or a FIFO: written as it is
        try:
            with open(p, "wb") as fh:
                fh.write(payload)
        except OSError as exc:
            raise InputError(f"{p}: cannot write there ({exc.strerror}).") from exc
        return p
    t = _target(p)
    folder = t.parent if str(t.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{t.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise InputError(f"{p}: cannot write there ({exc.strerror}).") from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
    except OSError as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise InputError(f"{p}: cannot write there ({exc.strerror}).") from exc
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return p, Path(tmp), t


def _sync_one(item: tuple[Path, Path]) -> None:
    """fsync the temporary of ``(given path, temporary)``."""
    p, tmp = item
    try:
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError as exc:
        raise InputError(f"{p}: cannot write there ({exc.strerror}).") from exc


def _sync_all(items: list[tuple[Path, Path]]) -> None:
    """fsync the temporary of every ``(given path, temporary)``, several at once (each call
    releases the GIL)."""
    if len(items) <= 1:
        for item in items:
            _sync_one(item)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=min(16, len(items))) as pool:
        list(pool.map(_sync_one, items))


def _commit(p: Path, tmp: Path, t: Path) -> None:
    """The synced temporary renamed onto the target, with the target's permissions."""
    try:
        if t.exists():
            try:
                os.chmod(tmp, t.stat().st_mode & 0o7777)
            except OSError:
                pass
        else:
            os.chmod(tmp, 0o644)
        os.replace(tmp, t)
    except OSError as exc:
        raise InputError(f"{p}: cannot write there ({exc.strerror}).") from exc
