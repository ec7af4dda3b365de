"""Writing a file atomically: what :meth:`dmpkit.DMP.save` and :func:`dmpkit.save` share."""

from __future__ import annotations

import os
import stat
import tempfile
import threading
from typing import Any

from ._errors import DMPError
from ._validate import show

__all__ = ["write_atomic"]


def _target(path: Any) -> str:
    """The file a save writes: ``path``, or the file a symbolic link at ``path`` points to (a
    plain ``open(path, "w")`` writes through the link, and so does the atomic save)."""
    try:
        target = os.fspath(path)
    except TypeError:
        raise DMPError(
            f"path: expected a str or os.PathLike, got {type(path).__name__} {show(path)}"
        ) from None
    if isinstance(target, bytes):
        target = os.fsdecode(target)
    return os.path.realpath(target) if os.path.islink(target) else target


def _umask() -> int:
    """The process umask, read without changing it where the platform allows (Linux), since
    ``os.umask`` can only be read by setting it, which races with other threads creating
    files."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


_UMASK_LOCK = threading.Lock()


def _fsync_directory(folder: str) -> None:
    """Makes the rename durable: the new directory entry is only on disk once the directory
    itself is synced. Best effort: some platforms (Windows) cannot open a directory."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


#: ``stat`` tests and names of the non-regular files a save refuses to replace.
_SPECIAL = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISDIR, "a directory"),
)


def write_atomic(path: Any, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same folder, flushed to disk
    and renamed over ``path`` (``os.replace``), so a reader, another writer or a crash never sees
    a partial file. If anything fails the temporary file is removed and ``path`` is unchanged.
    The new file gets the permissions an ``open(path, "w")`` would leave: those of the file it
    replaces, or ``0o666`` minus the umask for a new file. A symbolic link is followed.

    Only a regular file (or a new name) is written: renaming over a device node, a named pipe
    or a socket would replace it by a regular file for every process (saving onto ``/dev/null``
    as root would delete the null device), so those are refused. The rename gives the path a new
    file: other hard links to the old file keep the old content (the price of never showing a
    partial file).
    """
    target = _target(path)
    folder = os.path.dirname(os.path.abspath(target))
    try:
        st = os.stat(target)
    except OSError:
        mode = 0o666 & ~_umask()
    else:
        for test, kind in _SPECIAL:
            if test(st.st_mode):
                raise DMPError(
                    f"path: {target!r} is {kind}, not a regular file; a save writes a new file "
                    "and renames it over the path, which would replace it: save to a regular "
                    "file, or write model.to_json() to the stream yourself"
                )
        mode = stat.S_IMODE(st.st_mode)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(target)}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)  # mkstemp creates 0o600
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    _fsync_directory(folder)
