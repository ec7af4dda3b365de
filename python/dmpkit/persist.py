"""Saving and loading models: the versioned JSON format of FORMAT.md.

The Rust core reads and writes the format itself (``dmpkit_core::serde``), so a model saved from
Python can be loaded by a Rust program without Python; the NumPy backend writes the same
document. Floats are written in their shortest round-trip form, so a loaded model reproduces
rollouts bit for bit. Every file is checked on load by the core's reader (format name, version,
sizes, finiteness) before either backend uses it.
"""

from __future__ import annotations

import json
import os
import re
import stat
import tempfile
import threading
from types import SimpleNamespace
from typing import Any, Union

import numpy as np

from . import _constants
from ._backend import engines
from ._errors import DMPError
from ._validate import show

__all__ = ["save", "load", "dumps", "loads"]

PathLike = Union[str, "os.PathLike[str]"]

_KINDS = {"PositionEngine": "position", "OrientationEngine": "orientation"}


def _part(fit: Any, orientation: bool) -> dict[str, Any]:
    doc = {
        "weights": np.asarray(fit.weights).tolist(),
        "centers": np.asarray(fit.centers).tolist(),
        "widths": np.asarray(fit.widths).tolist(),
        "tau_demo": float(fit.tau_demo),
        "duration_demo": float(fit.duration_demo),
        "start": np.asarray(fit.start).tolist(),
        "goal": np.asarray(fit.goal).tolist(),
        "initial_velocity": np.asarray(fit.initial_velocity).tolist(),
        "plane_normal": None if fit.plane_normal is None else np.asarray(fit.plane_normal).tolist(),
    }
    if orientation:
        doc["initial_error"] = np.asarray(fit.initial_error).tolist()
    return doc


def _reference_document(dmp: Any) -> dict[str, Any]:
    from . import dmp as public

    eng = dmp._engine
    # by isinstance, not by class name: a user subclass (class MyDMP(PositionDMP)) is saved
    # as its base kind
    if isinstance(dmp, public.PositionDMP):
        kind = "position"
    elif isinstance(dmp, public.OrientationDMP):
        kind = "orientation"
    else:
        kind = "cartesian"
    pos = ori = None
    if kind == "position":
        pos = eng._fit
    elif kind == "orientation":
        ori = eng._fit
    else:
        pos, ori = eng._position._fit, eng._orientation._fit
    return {
        "format": "dmpkit-model",
        "version": 1,
        "kind": kind,
        "params": dmp.params,
        "position": None if pos is None else _part(pos, False),
        "orientation": None if ori is None else _part(ori, True),
    }


def dumps(dmp: Any) -> str:
    """The model as JSON text (FORMAT.md).

    Parameters
    ----------
    dmp : PositionDMP or OrientationDMP or CartesianDMP
        Fitted or not.
    """
    if dmp.backend == "rust":
        return str(dmp._engine.to_json())
    # repr() of a Python float is its shortest round-trip form, as the core writes it.
    return json.dumps(_reference_document(dmp), indent=2)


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


def save(dmp: Any, path: PathLike) -> None:
    """Write ``dmp`` to ``path`` as JSON (FORMAT.md), atomically.

    The document is written to a temporary file in the same folder, flushed to disk and then
    renamed over ``path`` (``os.replace``), so a reader, another writer or a crash never sees a
    partial file: ``path`` holds either its old content or the whole new model. If anything
    fails the temporary file is removed and ``path`` is unchanged. The new file gets the
    permissions an ``open(path, "w")`` would leave: those of the file it replaces, or
    ``0o666`` minus the umask for a new file.

    Parameters
    ----------
    dmp : PositionDMP or OrientationDMP or CartesianDMP
    path : str or path-like
        A symbolic link is followed: the file it points to is replaced.

    Raises
    ------
    OSError
        The folder does not exist or is not writable, the disk is full...
    """
    target = _target(path)
    data = dumps(dmp).encode("utf-8")
    folder = os.path.dirname(os.path.abspath(target))
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except OSError:
        mode = 0o666 & ~_umask()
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


def _fit_namespace(part: dict[str, Any]) -> SimpleNamespace:
    from .reference._engine import readonly

    scalars = ("tau_demo", "duration_demo")
    ns: dict[str, Any] = {k: float(part[k]) for k in scalars}
    for k, v in part.items():
        if k not in scalars:
            ns[k] = None if v is None else readonly(v)
    return SimpleNamespace(**ns)


def _limit_error(what: str, size: str, limit: int) -> DMPError:
    return DMPError(
        f"{what}: {size}, more than the largest model file accepted ({limit} bytes, "
        f"{limit / 2**20:.0f} MiB); a model at the kernel limit is far smaller, so this is not "
        "a dmpkit model"
    )


def loads(text: str, backend: str = "rust") -> Any:
    """A model from JSON text (FORMAT.md), on ``backend``.

    Parameters
    ----------
    text : str
        The document; a leading byte-order mark (U+FEFF) is ignored.
    backend : {"rust", "numpy"}

    Returns
    -------
    PositionDMP or OrientationDMP or CartesianDMP

    Raises
    ------
    DMPError
        Not a dmpkit model, an unknown version, or a corrupt file (the message says which);
        text that is not valid Unicode (a lone surrogate) or longer than the file size limit.
    """
    from . import dmp as public

    if not isinstance(text, str):
        raise DMPError(f"model text must be a str, got {type(text).__name__}")
    limit = int(_constants.MAX_MODEL_FILE_BYTES)
    if len(text) > limit:  # every character is at least one byte of the file it came from
        raise _limit_error("model text", f"{len(text)} characters", limit)
    if text.startswith("\ufeff"):
        text = text[1:]
    bad = _SURROGATE.search(text)
    if bad is not None:
        # a lone surrogate cannot be encoded as UTF-8, so the core could not even receive it
        raise DMPError(
            f"model text: a lone surrogate {bad.group()!r} at index {bad.start()} is not valid "
            "Unicode, so this is not a model file's text (decode files with dmpkit.load)"
        )
    core_engine = engines("rust").model_from_json(text)  # validates the file in one place
    kind = _KINDS.get(type(core_engine).__name__, "cartesian")
    cls = {
        "position": public.PositionDMP,
        "orientation": public.OrientationDMP,
        "cartesian": public.CartesianDMP,
    }[kind]
    doc = json.loads(text)
    model = cls(**doc["params"], backend=backend)
    if backend == "rust":
        model._engine = core_engine
        return model
    eng = model._engine
    if kind == "position" and doc["position"] is not None:
        eng._fit = _fit_namespace(doc["position"])
    elif kind == "orientation" and doc["orientation"] is not None:
        eng._fit = _fit_namespace(doc["orientation"])
    elif kind == "cartesian" and doc["position"] is not None:
        eng._position._fit = _fit_namespace(doc["position"])
        eng._orientation._fit = _fit_namespace(doc["orientation"])
    return model


_SURROGATE = re.compile("[\ud800-\udfff]")
_UTF8_BOM = b"\xef\xbb\xbf"


def load(path: PathLike, backend: str = "rust") -> Any:
    """Read a model saved by :func:`save` (or by the Rust core).

    At most ``MAX_MODEL_FILE_BYTES + 1`` bytes are read: a larger regular file is refused from
    its size without reading it, and an endless input (a device, a pipe) after that many
    bytes. The bytes must be UTF-8; a leading byte-order mark is ignored.

    Parameters
    ----------
    path : str or path-like
    backend : {"rust", "numpy"}

    Returns
    -------
    PositionDMP or OrientationDMP or CartesianDMP

    Raises
    ------
    DMPError
        Too large, not UTF-8 text, or not a valid model (see :func:`loads`).
    OSError
        The file cannot be opened or read.
    """
    try:
        name = os.fspath(path)
    except TypeError:
        raise DMPError(
            f"path: expected a str or os.PathLike, got {type(path).__name__} {show(path)}"
        ) from None
    limit = int(_constants.MAX_MODEL_FILE_BYTES)  # read at call time: tests lower it
    with open(name, "rb") as fh:
        info = os.fstat(fh.fileno())
        if stat.S_ISREG(info.st_mode) and info.st_size > limit:
            raise _limit_error(show(name), f"{info.st_size} bytes", limit)
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise _limit_error(show(name), f"more than {limit} bytes", limit)
    if data.startswith(_UTF8_BOM):
        data = data[len(_UTF8_BOM) :]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DMPError(
            f"{show(name)} is not a text file / not UTF-8 (invalid byte at offset {exc.start}): "
            "not a dmpkit model"
        ) from None
    del data  # the text is all that is needed; do not hold both copies of a large file
    return loads(text, backend)


def _restore(*args: Any) -> Any:
    """Pickle and copy support: rebuild a model from its JSON text.

    ``_restore(cls, text, backend)`` makes an instance of ``cls`` (a user subclass stays one,
    without calling its ``__init__``, as pickle does for plain objects); ``_restore(text,
    backend)`` is the form written by earlier versions.
    """
    if len(args) == 2:
        return loads(*args)
    cls, text, backend = args
    model = loads(text, backend)
    if type(model) is cls:
        return model
    if not (isinstance(cls, type) and issubclass(cls, type(model))):
        raise DMPError(
            f"pickle: the document holds a {type(model).__name__}, which cannot be restored as "
            f"a {getattr(cls, '__name__', show(cls))}"
        )
    out: Any = object.__new__(cls)  # as pickle does: no __init__, whose signature may differ
    out.__dict__.update(model.__dict__)
    return out
