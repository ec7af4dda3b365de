"""Argument checking shared by both backends: coerce to float64, check shapes and finiteness,
and raise :class:`~dmpkit.DMPError` naming the argument, what was wrong and what to do."""

from __future__ import annotations

import math
import numbers
import reprlib
from fractions import Fraction
from typing import Any

import numpy as np

from ._constants import MAX_KERNELS, MIN_STEP_REL, QUAT_MIN_NORM
from ._errors import DMPError, DMPWarning

__all__ = [
    "SHOW_MAX_CHARS",
    "as_array",
    "as_vector",
    "as_rows",
    "as_samples",
    "as_times",
    "as_quat",
    "as_quats",
    "positive",
    "non_negative",
    "option",
    "kernel_count",
    "optional_positive",
    "integer",
    "show",
    "check_allocation",
]


#: Longest echo of a user value in an error message (characters of its repr): a message must stay
#: readable, and echoing a 200 MB string or a 10**1000 integer would build a huge message.
SHOW_MAX_CHARS = 80

# Seconds per base unit of numpy's datetime64 / timedelta64, as exact fractions (numpy's own
# conversion would round through float or overflow int64 at nanoseconds).
_TIME_UNIT_SECONDS = {
    "W": Fraction(604800),
    "D": Fraction(86400),
    "h": Fraction(3600),
    "m": Fraction(60),
    "s": Fraction(1),
    "ms": Fraction(1, 10**3),
    "us": Fraction(1, 10**6),
    "ns": Fraction(1, 10**9),
    "ps": Fraction(1, 10**12),
    "fs": Fraction(1, 10**15),
    "as": Fraction(1, 10**18),
}


class _ShortRepr(reprlib.Repr):
    """``reprlib`` with an int formatter that never converts a huge int to decimal (that is
    quadratic, and refused beyond ``sys.get_int_max_str_digits()``)."""

    def repr_int(self, x: int, level: int) -> str:
        return _int_text(x)


_SHORT = _ShortRepr()
_SHORT.maxstring = _SHORT.maxother = _SHORT.maxlong = SHOW_MAX_CHARS


def _int_text(x: int) -> str:
    # 256 bits is at most 78 decimal digits: short enough to print exactly.
    if x.bit_length() <= 256:
        return int.__repr__(x)
    exponent = math.log10(abs(x))  # accurate to ~1e-16 relative; never builds the digits
    whole = math.floor(exponent)
    sign = "-" if x < 0 else ""
    return f"{sign}{10 ** (exponent - whole):.3f}e+{whole} (an int of about {whole + 1} digits)"


def show(value: Any) -> str:
    """The ``repr`` of a user value for an error message, cut to about ``SHOW_MAX_CHARS``.

    Parameters
    ----------
    value : object
        Anything the caller passed.

    Returns
    -------
    str
        ``repr(value)`` when it is short; otherwise its first ``SHOW_MAX_CHARS`` characters,
        ``...`` and the original length. Huge integers are described by their size, strings and
        containers are cut before their ``repr`` is built, so the cost does not grow with the
        value.
    """
    if isinstance(value, (str, bytes, bytearray)):
        if len(value) <= SHOW_MAX_CHARS:
            return repr(value)
        unit = "characters" if isinstance(value, str) else "bytes"
        return (
            f"{repr(value[:SHOW_MAX_CHARS])}... (a {type(value).__name__} of {len(value)} {unit})"
        )
    if isinstance(value, int) and not isinstance(value, bool):
        return _int_text(int(value))
    if isinstance(value, (list, tuple, dict, set, frozenset)):
        # reprlib abbreviates the items (it never builds the whole repr of a long list)
        text = _SHORT.repr(value)
        if "..." not in text and len(text) <= SHOW_MAX_CHARS:
            return text
        n = len(value)
        size = f"(a {type(value).__name__} of {n} item{'' if n == 1 else 's'})"
        if len(text) <= SHOW_MAX_CHARS:
            return f"{text} {size}"
        return f"{text[:SHOW_MAX_CHARS]}... {size}"
    try:
        text = repr(value)
    except Exception:  # a user object whose __repr__ fails must not hide the real error
        return f"<{type(value).__name__} object>"
    if len(text) <= SHOW_MAX_CHARS:
        return text
    return f"{text[:SHOW_MAX_CHARS]}... ({len(text)} characters)"


def _scientific(n: int) -> str:
    """``n`` as ``d.ddde+XX``, also beyond float64's range."""
    try:
        return f"{float(n):.3e}"
    except OverflowError:
        exponent = math.log10(n)
        whole = math.floor(exponent)
        return f"{10 ** (exponent - whole):.3f}e+{whole}"


def check_allocation(n_bytes: int, name: str, what: str) -> None:
    """Refuse a request whose arrays would take more than the memory limit
    (:func:`dmpkit.get_memory_limit`).

    Parameters
    ----------
    n_bytes : int
        Bytes the call would allocate (a Python int: no overflow).
    name : str
        The argument that sets the size, for the message.
    what : str
        What would be allocated, e.g. ``"(steps + 1) samples of 8 * 52 bytes"``.
    """
    from .limits import get_memory_limit

    limit = get_memory_limit()
    if n_bytes > limit:
        raise DMPError(
            f"{name}: the result would need {_scientific(n_bytes)} bytes ({what}), more than the "
            f"memory limit of {limit} bytes per call; ask for fewer samples (a runner can be "
            "stepped for as long as needed without storing every sample), or raise the limit "
            "with dmpkit.set_memory_limit"
        )


def _unmasked(x: Any, name: str) -> Any:
    """The data of a ``numpy.ma.MaskedArray`` without a masked element (else an error)."""
    if not isinstance(x, np.ma.MaskedArray):
        return x
    mask = np.ma.getmaskarray(x)
    if mask.any():
        first = tuple(int(i) for i in np.argwhere(mask)[0])
        where = first[0] if len(first) == 1 else first
        raise DMPError(
            f"{name}: a masked array with masked elements (first at index {where}); fill or drop "
            "masked samples (e.g. x.filled(value), or index with ~x.mask) before passing it"
        )
    return np.ma.getdata(x)


def as_array(x: Any, name: str) -> np.ndarray:
    """``x`` as a float64 array: real numbers only, masked arrays only without masked elements.

    Parameters
    ----------
    x : array_like
    name : str
        The argument's name, for the message.

    Returns
    -------
    ndarray
        float64; a view of ``x`` when it already is one.

    Raises
    ------
    DMPError
        Complex values, masked elements, ragged nesting, values too large for a float64, or
        anything else numpy cannot convert.
    """
    x = _unmasked(x, name)
    try:
        # before the float conversion: casting complex to float drops the imaginary part with a
        # ComplexWarning, which would accept a wrong value
        if np.iscomplexobj(x):
            raise DMPError(f"{name}: complex values are not accepted; give real numbers")
        a = np.asarray(x, dtype=np.float64)
    except DMPError:
        raise
    except (TypeError, ValueError, OverflowError) as exc:
        raise DMPError(
            f"{name}: cannot be converted to a float64 array ({_cut(str(exc))}); give a "
            "rectangular array of real numbers"
        ) from None
    return a


_array = as_array


def _cut(text: str) -> str:
    # numpy's conversion messages may quote the offending element
    if len(text) <= 2 * SHOW_MAX_CHARS:
        return text
    return f"{text[: 2 * SHOW_MAX_CHARS]}..."


def _finite(a: np.ndarray, name: str) -> None:
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise DMPError(f"{name}: contains NaN or inf (first at index {tuple(int(i) for i in bad)})")


def as_vector(x: Any, name: str, length: int = 3) -> np.ndarray:
    """A finite float64 vector of shape ``(length,)``."""
    a = _array(x, name)
    if a.shape != (length,):
        raise DMPError(f"{name}: expected shape ({length},), got {a.shape}")
    _finite(a, name)
    return np.ascontiguousarray(a)


def as_rows(x: Any, name: str, width: int = 3, n: int | None = None, rows: str = "T") -> np.ndarray:
    """A finite, C-contiguous float64 array of shape ``(T, width)`` (``T = n`` if given;
    ``rows`` names the row count in messages: ``"T"`` samples, ``"M"`` obstacles, ...)."""
    a = _array(x, name)
    if a.ndim != 2 or a.shape[1] != width:
        raise DMPError(f"{name}: expected shape ({rows}, {width}), got {a.shape}")
    if n is not None and a.shape[0] != n:
        raise DMPError(f"{name}: expected {n} rows (one per time stamp), got {a.shape[0]}")
    _finite(a, name)
    return np.ascontiguousarray(a)


def as_samples(x: Any, name: str, n: int, dims: int | None = None) -> np.ndarray:
    """A demonstration's samples: a finite, C-contiguous float64 array of shape ``(n, D)`` with
    ``D >= 1`` (``D = dims`` when the model's dimension is fixed)."""
    a = _array(x, name)
    if a.ndim == 1 and dims is None:
        raise DMPError(
            f"{name}: expected shape (T, D), got {a.shape}; a motion of one coordinate is "
            f"{name}[:, None], shape (T, 1)"
        )
    if dims is not None:
        return as_rows(a, name, dims, n)
    if a.ndim != 2 or a.shape[1] < 1:
        raise DMPError(f"{name}: expected shape (T, D) with D >= 1, got {a.shape}")
    return as_rows(a, name, a.shape[1], n)


def _datetime_seconds(a: np.ndarray, name: str) -> np.ndarray:
    """Seconds since the first stamp of a datetime64 / timedelta64 array, computed exactly in
    the array's integer unit before the one conversion to float."""
    if a.ndim == 1 and a.size and np.any(np.isnat(a)):
        k = int(np.argmax(np.isnat(a)))
        raise DMPError(
            f"{name}: contains NaT (a missing time stamp) at index {k}; drop that sample or "
            "fill it before fitting"
        )
    if a.ndim != 1 or a.size == 0:
        return a.view(np.int64).astype(np.float64)  # the shape checks of as_times report it
    unit, count = np.datetime_data(a.dtype)
    if a.dtype.kind == "M" and unit in ("Y", "M"):
        # calendar years and months differ in length; as dates they convert to days exactly
        a = a.astype("M8[D]")
        unit, count = "D", 1
    if unit not in _TIME_UNIT_SECONDS:
        raise DMPError(
            f"{name}: a {a.dtype} array has no fixed length in seconds (unit {unit!r}); convert "
            "it to a fixed unit first, e.g. t.astype('timedelta64[ns]')"
        )
    ticks = a.view(np.int64)
    rel = ticks - ticks[0]
    # int64 wraps silently; a wrapped difference has the wrong sign
    if np.any((rel < 0) != (ticks < ticks[0])):
        raise DMPError(f"{name}: the time stamps span more than numpy's int64 range")
    factor = count * _TIME_UNIT_SECONDS[unit]
    if factor.denominator == 1:
        return rel.astype(np.float64) * float(factor.numerator)
    if factor.numerator == 1:
        # 10**k is exact in float64 for k <= 22: one correctly rounded division per stamp
        return rel.astype(np.float64) / float(factor.denominator)
    return rel.astype(np.float64) * float(factor.numerator) / float(factor.denominator)


def as_times(t: Any, name: str = "t") -> np.ndarray:
    """Demonstration time stamps: ``(T,)``, ``T >= 3``, finite, strictly increasing, and no step
    shorter than ``MIN_STEP_REL`` times the median step.

    ``numpy.datetime64`` and ``numpy.timedelta64`` arrays (e.g. a pandas index's
    ``.to_numpy()``) are converted to float seconds relative to their first stamp; the DMP
    depends only on ``t - t[0]``, so nothing is lost.
    """
    t = _unmasked(t, name)
    if not isinstance(t, np.ndarray):
        try:
            t = np.asarray(t)  # a list of numpy datetimes becomes a datetime64 array
        except (TypeError, ValueError, OverflowError):
            pass  # as_array reports it
    dated = isinstance(t, np.ndarray) and t.dtype.kind in "mM"  # its unit is known
    if dated:
        a = _datetime_seconds(t, name)
    else:
        try:
            a = _array(t, name)
        except DMPError as exc:
            raise DMPError(
                f"{exc}; time stamps are float seconds, or a numpy datetime64 / timedelta64 "
                "array (for pandas, index.to_numpy())"
            ) from None
    if a.ndim != 1:
        raise DMPError(f"{name}: expected shape (T,), got {a.shape}")
    if a.shape[0] < 3:
        raise DMPError(
            f"{name}: a demonstration needs at least 3 samples (second-order derivatives), "
            f"got {a.shape[0]}"
        )
    _finite(a, name)
    d = np.diff(a)
    d_min, d_max = float(d.min()), float(d.max())
    if d_min <= 0:
        k = int(np.argmax(d <= 0))
        raise DMPError(
            f"{name}: time stamps must be strictly increasing, but {name}[{k + 1}] = {a[k + 1]} "
            f"<= {name}[{k}] = {a[k]}"
        )
    if not dated and float(a[-1] - a[0]) >= MS_DURATION and d_max >= MS_STEP:
        med_ms = float(np.median(d))
        if med_ms >= MS_STEP:
            import warnings

            warnings.warn(
                f"{name}: the time stamps look like milliseconds (median step {med_ms:g}, "
                f"duration {float(a[-1] - a[0]):g}); dmpkit takes seconds: pass {name} / 1000 "
                "if they are milliseconds",
                DMPWarning,
                stacklevel=3,
            )
    # the median is at most the longest step: when no step is below MIN_STEP_REL times the
    # longest, none is below that fraction of the median, and the median is not needed
    if d_min >= MIN_STEP_REL * d_max:
        return np.ascontiguousarray(a)
    med = float(np.median(d))
    short = d < MIN_STEP_REL * med
    if np.any(short):
        k = int(np.argmax(short))
        raise DMPError(
            f"{name}: the step from {name}[{k}] = {float(a[k])!r} to {name}[{k + 1}] = "
            f"{float(a[k + 1])!r} is {float(d[k])!r} s, below {MIN_STEP_REL:g} times the median "
            f"step {med!r} s: the "
            "numerical derivatives over it would amplify the position noise by the inverse "
            f"ratio; drop the duplicate sample {name}[{k + 1}] or resample the demonstration"
        )
    return np.ascontiguousarray(a)


#: Demonstration time stamps whose median step is at least MS_STEP over at least MS_DURATION
#: look like milliseconds (a demonstration sampled at 1 Hz or slower for a minute is rare; a
#: 500 Hz one stamped in ms has 2 "s" steps): a DMPWarning, not a refusal.
MS_STEP = 1.0
MS_DURATION = 60.0

#: A quaternion argument whose norm is off 1 by more than this draws a DMPWarning (it is still
#: normalised): a unit quaternion read from a file or a robot is 1 to ~1e-7, so a larger error
#: means the input is likely not a quaternion in ``w, x, y, z`` order at all. (A check of the
#: Python layer only: the core normalises without a word, as its callers are programs.)
QUAT_NORM_WARN = 1e-3


def _check_quat_norms(a: np.ndarray, name: str) -> None:
    # the plain sum of squares, and for the rows where it left the normal range the norm scaled
    # by the largest component: huge (1e200) quaternions are valid and must not overflow
    rows = a.reshape(-1, 4)
    sq = np.einsum("ij,ij->i", rows, rows)
    norms = np.sqrt(sq)
    odd = ~(np.isfinite(sq) & (sq >= np.finfo(np.float64).tiny))
    if np.any(odd):
        b = rows[odd]
        s = np.max(np.abs(b), axis=-1, keepdims=True)
        norms[odd] = np.linalg.norm(b / np.where(s > 0, s, 1.0), axis=-1) * s[:, 0]
    if np.any(norms < QUAT_MIN_NORM):
        k = int(np.argmin(norms))
        where = "" if a.ndim == 1 else f" (row {k})"
        raise DMPError(
            f"{name}: quaternion norm {float(np.min(norms)):.3g} < {QUAT_MIN_NORM:g}{where}; "
            "give unit quaternions in w, x, y, z order"
        )
    off = np.abs(norms - 1.0)
    if np.any(off > QUAT_NORM_WARN):
        import warnings

        k = int(np.argmax(off))
        where = "" if a.ndim == 1 else f" (row {k})"
        warnings.warn(
            f"{name}: quaternion norm {float(norms[k]):.6g}{where} is not 1 (off by more than "
            f"{QUAT_NORM_WARN:g}); it is normalised, but a non-unit 'quaternion' is often "
            "something else (angles, scalar-last x, y, z, w order): check the input",
            DMPWarning,
            stacklevel=4,
        )


def _rotation_quats(x: Any) -> Any:
    """A ``scipy.spatial.transform.Rotation`` (anything with ``as_quat`` and ``as_matrix``) as
    scalar-first quaternions; SciPy's ``as_quat()`` is scalar last. Anything else unchanged."""
    if callable(getattr(x, "as_quat", None)) and callable(getattr(x, "as_matrix", None)):
        q = np.asarray(x.as_quat(), dtype=np.float64)
        return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)
    return x


def as_quat(x: Any, name: str) -> np.ndarray:
    """A finite quaternion ``(4,)`` in ``w, x, y, z`` order with norm >= QUAT_MIN_NORM; a
    ``scipy.spatial.transform.Rotation`` is accepted (converted from its scalar-last order)."""
    a = as_vector(_rotation_quats(x), name, 4)
    _check_quat_norms(a, name)
    return a


def as_quats(x: Any, name: str, n: int | None = None) -> np.ndarray:
    """A quaternion sequence ``(T, 4)``, ``w, x, y, z``; sign flips are allowed; a
    ``Rotation`` stack is accepted."""
    a = as_rows(_rotation_quats(x), name, 4, n)
    _check_quat_norms(a, name)
    return a


def as_weights(x: Any, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """Kernel weights of exactly ``shape``: ``(N, D)`` for one set, ``(B, N, D)`` with
    ``B = -1`` (any) for a batch; finite, C-contiguous float64. (The engines refuse a coordinate
    whose weights sum beyond the floating-point range.)"""
    a = _array(x, name)
    want = tuple(shape)
    if a.ndim != len(want) or any(w not in (-1, n) for w, n in zip(want, a.shape)):
        shown = ", ".join("B" if w == -1 else str(w) for w in want)
        raise DMPError(
            f"{name}: expected shape ({shown}) (n_kernels x dimensions, as the model's weights"
            f"{' per item' if len(want) == 3 else ''}), got {a.shape}"
        )
    _finite(a, name)
    return np.ascontiguousarray(a)


def batch_items(
    starts: Any,
    goals: Any,
    names: tuple[str, str],
    convert_one: Any,
    convert_rows: Any,
    items: int | None,
    fixed_by: str = "weights",
) -> tuple[np.ndarray, np.ndarray]:
    """Starts and goals of a batch as ``(B, ·)`` arrays. Either may be a single point, shared
    by every item (broadcast); ``items`` is B when something else fixes it: a weight batch, or
    (a Cartesian batch) the other part's rows, named by ``fixed_by``."""
    arrays = []
    for x, name in zip((starts, goals), names):
        a = _array(_rotation_quats(x), name)  # a Rotation stack: its (B, 4) quaternions
        arrays.append((convert_one(a, name) if a.ndim == 1 else convert_rows(a, name), name))
    rows = [a.shape[0] for a, _ in arrays if a.ndim == 2]
    if len(rows) == 2 and rows[0] != rows[1]:
        raise DMPError(f"{names[1]}: {rows[1]} goals for {rows[0]} starts; give one goal per start")
    if items is not None and rows and rows[0] != items:
        what = names[0] if arrays[0][0].ndim == 2 else names[1]
        if fixed_by == "weights":
            raise DMPError(
                f"weights: {items} weight sets for {rows[0]} rows of {what}; give one weight "
                "set per item, or one start and one goal for all"
            )
        raise DMPError(
            f"{what}: {rows[0]} rows for a batch of {items} items ({fixed_by} has {items}); give "
            "one row per item, or one value shared by all"
        )
    b = items if items is not None else (rows[0] if rows else None)
    if b is None:
        raise DMPError(
            f"{names[0]}, {names[1]}: a batch needs (B, ...) arrays with one row per item, or "
            "weights of shape (B, N, D) for one start and goal; for a single rollout call "
            "rollout()"
        )
    out = tuple(
        np.ascontiguousarray(np.broadcast_to(a, (b,) + a.shape)) if a.ndim == 1 else a
        for a, _ in arrays
    )
    return out[0], out[1]


def leading_rows(x: Any) -> int | None:
    """The number of rows of a ``(B, ·)`` batch argument, or None for a single value (or
    something the converters will refuse with the reason)."""
    try:
        shape = np.shape(_rotation_quats(x))
    except (TypeError, ValueError):
        return None
    return int(shape[0]) if len(shape) == 2 else None


def _real(v: Any, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise DMPError(f"{name}: expected a real number, got {type(v).__name__} {show(v)}")
    value: Any = v
    try:
        return float(value)
    except OverflowError:  # an int beyond float64's range: report it as the non-finite value it is
        return math.inf if value > 0 else -math.inf


def positive(v: Any, name: str) -> float:
    """A finite real number > 0."""
    f = _real(v, name)
    if not (np.isfinite(f) and f > 0):
        raise DMPError(f"{name} must be a finite number > 0, got {show(v)}")
    return f


def optional_positive(v: Any, name: str) -> float | None:
    """``None`` or a finite real number > 0."""
    return None if v is None else positive(v, name)


def non_negative(v: Any, name: str) -> float:
    """A finite real number >= 0."""
    f = _real(v, name)
    if not (np.isfinite(f) and f >= 0):
        raise DMPError(f"{name} must be a finite number >= 0, got {show(v)}")
    return f


def option(v: Any, name: str, allowed: tuple[str, ...]) -> str:
    """One of the ``allowed`` spellings."""
    if not isinstance(v, str) or v not in allowed:
        choices = ", ".join(repr(a) for a in allowed)
        raise DMPError(f"{name} must be one of {choices}, got {show(v)}")
    return v


def integer(v: Any, name: str, low: int, high: int) -> int:
    """An integer (not a bool) in ``[low, high]``.

    Parameters
    ----------
    v : object
    name : str
        The argument's name, for the message.
    low, high : int
        Inclusive bounds.
    """
    if isinstance(v, bool) or not isinstance(v, numbers.Integral) or not low <= int(v) <= high:
        raise DMPError(f"{name} must be an integer in [{low}, {high}], got {show(v)}")
    return int(v)


def kernel_count(v: Any) -> int:
    """``n_kernels``: an integer >= 2."""
    return integer(v, "n_kernels", 2, MAX_KERNELS)
