"""Saving and loading models: the versioned JSON format of FORMAT.md.

This module only does file and text I/O: the engines write the document (``to_json``) and read
it (``model_from_json``), the compiled core for the Rust backend (``dmpkit_core::model_file``, so
a model saved from Python loads in a Rust program without Python) and the NumPy reference for
its own backend, after the core's reader has checked the file (format name, version, sizes,
finiteness). Floats are written in their shortest round-trip form, so a loaded model reproduces
rollouts bit for bit.
"""

from __future__ import annotations

import os
import re
import stat
from typing import Any, Union

from . import _constants
from ._errors import DMPError
from ._files import write_atomic
from ._validate import show
from .dmp import DMP, CartesianDMP, OrientationDMP, model_from_json
from .dmp import _restore as _restore  # pickles of earlier versions name persist._restore
from .options import Backend

__all__ = ["save", "load", "dumps", "loads"]

PathLike = Union[str, "os.PathLike[str]"]


def dumps(dmp: Any) -> str:
    """The model as JSON text (FORMAT.md), as its engine writes it (both backends write the
    same document: the same fields and values, so a loaded model rolls out bit for bit alike;
    the text itself may spell a float differently).

    Parameters
    ----------
    dmp : DMP or PositionDMP or OrientationDMP or CartesianDMP
        Fitted or not.

    Returns
    -------
    str
        The document; :func:`loads` reads it back.
    """
    return str(dmp.to_json())


def save(dmp: Any, path: PathLike) -> None:
    """Write ``dmp`` to ``path`` as JSON (FORMAT.md), atomically.

    The document is written to a temporary file in the same folder, flushed to disk and then
    renamed over ``path`` (``os.replace``), so a reader, another writer or a crash never sees a
    partial file: ``path`` holds either its old content or the whole new model. If anything
    fails the temporary file is removed and ``path`` is unchanged. The new file gets the
    permissions an ``open(path, "w")`` would leave: those of the file it replaces, or
    ``0o666`` minus the umask for a new file. Only a regular file (or a new name) is written: a
    device node, a named pipe or a socket at ``path`` is refused (the rename would replace it).
    Other hard links to the old file keep the old content.

    Parameters
    ----------
    dmp : DMP or PositionDMP or OrientationDMP or CartesianDMP
    path : str or path-like
        A symbolic link is followed: the file it points to is replaced.

    Raises
    ------
    OSError
        The folder does not exist or is not writable, the disk is full...
    """
    write_atomic(path, dumps(dmp).encode("utf-8"))


def _limit_error(what: str, size: str, limit: int) -> DMPError:
    return DMPError(
        f"{what}: {size}, more than the largest model file accepted ({limit} bytes, "
        f"{limit / 2**20:.0f} MiB); a model at the kernel limit is far smaller, so this is not "
        "a dmpkit model"
    )


def loads(text: str, backend: Backend = "rust") -> DMP | OrientationDMP | CartesianDMP:
    """A model from JSON text (FORMAT.md), on ``backend``.

    Parameters
    ----------
    text : str
        The document; a leading byte-order mark (U+FEFF) is ignored.
    backend : {"rust", "numpy"}
        The engine of the loaded model.

    Returns
    -------
    DMP or PositionDMP or OrientationDMP or CartesianDMP
        The model of the document's kind, on ``backend``; its rollouts are those of the saved
        model, bit for bit.

    Raises
    ------
    DMPError
        Not a dmpkit model, an unknown version, or a corrupt file (the message says which);
        text that is not valid Unicode (a lone surrogate) or longer than the file size limit.
    """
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
    return model_from_json(text, backend)


_SURROGATE = re.compile("[\ud800-\udfff]")
_UTF8_BOM = b"\xef\xbb\xbf"


def load(path: PathLike, backend: Backend = "rust") -> DMP | OrientationDMP | CartesianDMP:
    """Read a model saved by :func:`save` (or by the Rust core).

    At most ``MAX_MODEL_FILE_BYTES + 1`` bytes are read: a larger regular file is refused from
    its size without reading it, and an endless input (a device, a pipe) after that many
    bytes. The bytes must be UTF-8; a leading byte-order mark is ignored.

    Parameters
    ----------
    path : str or path-like
        The file written by :func:`save`.
    backend : {"rust", "numpy"}
        The engine of the loaded model.

    Returns
    -------
    DMP or PositionDMP or OrientationDMP or CartesianDMP
        The model of the document's kind, on ``backend``; its rollouts are those of the saved
        model, bit for bit.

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
