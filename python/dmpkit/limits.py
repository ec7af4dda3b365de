"""The memory bound of one call.

Every call whose result or work arrays grow with its arguments (a rollout's length, a batch's
size, a least-squares fit's kernels, a CLIK run's steps) first compares the bytes it will need
with a process-wide limit, 2 GiB by default, and refuses with a :class:`~dmpkit.DMPError` that
names the sizes and what to do (a larger ``dt``, chunks of a batch, fewer kernels) instead of
letting the allocation take the machine's memory or abort the interpreter. Within the limit, an
allocation the machine cannot satisfy raises :class:`MemoryError`. Both backends share the limit,
which lives in the compiled core.
"""

from __future__ import annotations

import contextlib
import numbers
import threading
from collections.abc import Iterator

from . import _core
from ._errors import DMPError

__all__ = ["get_memory_limit", "set_memory_limit", "memory_limit", "check_bytes"]


def get_memory_limit() -> int:
    """The current limit, in bytes (default ``2**31``, 2 GiB).

    Returns
    -------
    int
        The bytes one call may allocate for its results and work arrays.
    """
    return int(_core.get_memory_limit())


def set_memory_limit(nbytes: int) -> int:
    """Set the limit for every later call in this process; returns the previous limit.

    Parameters
    ----------
    nbytes : int
        Bytes one call may allocate, ``1 <= nbytes < 2**64``.

    Returns
    -------
    int
        The previous limit, in bytes.

    Raises
    ------
    DMPError
        ``nbytes`` is not a positive integer.
    """
    n = _checked(nbytes)
    with _BLOCKS_LOCK:
        if _BLOCKS:
            # inside memory_limit blocks: the innermost block's limit changes, so that the
            # blocks still restore what was in force before the first of them
            _BLOCKS[-1][1] = n
        return int(_core.set_memory_limit(n))


def _checked(nbytes: int) -> int:
    if isinstance(nbytes, bool) or not isinstance(nbytes, numbers.Integral):
        raise DMPError(f"nbytes must be a positive integer number of bytes, got {nbytes!r:.80}")
    if not 1 <= int(nbytes) < 2**64:
        raise DMPError(f"nbytes must be in [1, 2**64 - 1], got {int(nbytes):.3e}")
    return int(nbytes)


#: The ``memory_limit`` blocks open now, in the order they were entered, each ``[token,
#: limit]``, and the limit in force before the first one: the limit is process-wide, so blocks
#: of several threads share it; a lock keeps the stack and the core's limit consistent.
_BLOCKS: list[list] = []
_BASE = [0]
_BLOCKS_LOCK = threading.Lock()


@contextlib.contextmanager
def memory_limit(nbytes: int) -> Iterator[None]:
    """Use another limit inside a ``with`` block (restored on exit, also on error).

    The limit is process-wide (the compiled core holds one): while blocks of several threads
    overlap, the latest block's limit applies to all of them; when a block ends, the limit of the
    latest block still open applies again, and once every block has ended, the limit in force
    before the first one. Blocks may end in any order.

    Parameters
    ----------
    nbytes : int
        Bytes one call may allocate inside the block, ``1 <= nbytes < 2**64``.

    Yields
    ------
    None
        The block runs with the limit set.
    """
    n = _checked(nbytes)
    token = object()
    with _BLOCKS_LOCK:
        if not _BLOCKS:
            _BASE[0] = int(_core.get_memory_limit())
        _BLOCKS.append([token, n])
        _core.set_memory_limit(n)
    try:
        yield
    finally:
        with _BLOCKS_LOCK:
            _BLOCKS[:] = [b for b in _BLOCKS if b[0] is not token]
            _core.set_memory_limit(_BLOCKS[-1][1] if _BLOCKS else _BASE[0])


def check_bytes(nbytes: float, what: str, hint: str) -> None:
    """Refuse a call that needs ``nbytes`` when they exceed the limit.

    ``what`` names the call and its sizes (``"a rollout of 50000001 samples"``), ``hint`` says
    what to do instead; the message has the same form as the compiled core's.
    """
    limit = get_memory_limit()
    if nbytes > limit:
        raise DMPError(
            f"{what} needs {_show_bytes(nbytes)} of memory, more than the limit of "
            f"{_show_bytes(limit)}; {hint} (or raise the limit with dmpkit.set_memory_limit)"
        )


def _show_bytes(b: float) -> str:
    for scale, unit in ((1e12, "TB"), (1e9, "GB"), (1e6, "MB"), (1e3, "kB")):
        if b >= scale:
            return f"{b / scale:.2f} {unit} ({int(b)} bytes)"
    return f"{int(b)} bytes"
