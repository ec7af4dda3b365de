"""Task metrics of the paper's experiments (Koutras & Doulgeri, RO-MAN 2020): whether a poured
bottle spills and how far it tilts while carried (section VI, pouring: ``global`` pours into the
cup, ``original`` and ``bio`` spill), whether the "R" stroke still returns to itself (section VI,
the "R" on the wall: ``bio`` leaves an unconnected line), the early speed peak of ``bio``
(section III), a coarse reach check of an arm, and the Wilson interval for success rates over
repeated trials. Re-exported by :mod:`dmpkit.metrics`.

Positions are ``(T, 3)`` in metres, quaternions ``(T, 4)`` scalar first ``w, x, y, z``, times
``(T,)`` in seconds; a body-frame vector ``v`` is turned into the world frame by
``Q ⊗ [0, v] ⊗ Q̄`` (:func:`dmpkit.quaternion.quat_to_rotation`).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any

import numpy as np

from ._errors import DMPError
from ._validate import (
    as_array,
    as_quats,
    as_rows,
    as_samples,
    as_times,
    as_vector,
    integer,
    non_negative,
    positive,
    show,
)
from .quaternion import quat_conj, quat_mul, quat_normalize

__all__ = [
    "CRITICAL_TILT",
    "EARLY_FRACTION",
    "MIN_SEPARATION",
    "SPILL_ANGLES_DEG",
    "TRANSPORT_DISTANCE",
    "WILSON_CONFIDENCE",
    "EarlyBurst",
    "SpillReport",
    "StrokeGap",
    "TransportTilt",
    "early_burst",
    "reach_violations",
    "spill",
    "spill_at_angles",
    "stroke_gap",
    "tool_tilt",
    "transport_tilt",
    "wilson_interval",
]

#: Default transport band of :func:`transport_tilt` (m): samples whose tool point is farther
#: than this from the goal count as carrying, the rest as pouring. The pour happens at the goal
#: (the tool ends the motion there, over the cup), so tilting to pour is expected close to it;
#: 10 cm, about half a bottle's length, keeps that out of the band and leaves the rest of the
#: approach in it.
TRANSPORT_DISTANCE = 0.10

#: Default tilt (rad) beyond which liquid flows out of the bottle, for :func:`spill`. For a
#: cylinder of height H and radius r with its mouth on its axis, filled to a fraction f, the
#: liquid reaches the mouth at ``tan(theta) = (3 pi / 2)(1 - f) H / r`` while its surface still
#: cuts the side wall (``tan(theta) <= H / r``), and lying down (90°) when half full: a bottle 6
#: radii tall flows at 60° when 94 % full, at 75° when 87 % full, at 90° when half full. 75°
#: stands for a well-filled bottle, where a spill matters most.
CRITICAL_TILT = math.radians(75.0)

#: Critical tilts (degrees) of :func:`spill_at_angles`: by the model above, a nearly full (60°),
#: well-filled (75°) and half-full (90°) bottle, so a spill verdict can be shown not to hang on
#: the fill level.
SPILL_ANGLES_DEG = (60, 75, 90)

#: Default smallest separation of the two samples :func:`stroke_gap` pairs, as a fraction of
#: the demonstration's path length between them. Samples close along the stroke are trivially
#: close in space; a letter returns to itself only after a good part of the stroke (the shipped
#: "R" goes from the middle of its stem round the bowl and back in 60 % of it), while at 5 % the
#: sharp turn into the R's leg would be taken for the return. Measured along the path, not in
#: samples: the pen slows to rest at the stroke's end, where the shipped R's last 10 % of samples
#: lie within 5 mm of each other.
MIN_SEPARATION = 0.10

#: Default early window of :func:`early_burst`, as a fraction of the motion's duration. A
#: bell-shaped (human) speed profile is still rising through its first fifth (minimum jerk: at
#: 41 % of its peak at 20 %), while ``bio``'s early peak (section III) lies inside it: a peak in
#: the window comparable to the whole motion's is the burst.
EARLY_FRACTION = 0.2

#: Default confidence of :func:`wilson_interval`: the customary 95 % interval.
WILSON_CONFIDENCE = 0.95

# A time stamp this close (relative to the duration) to the early window's end counts as
# inside: stamps from numpy.linspace land on a round boundary only up to a few ulps.
_WINDOW_ROUND_OFF = 1e-12

# Elements of one block of pairwise differences in stroke_gap: 2**22 float64 are 32 MB, small
# enough for any machine, and a 5000-sample stroke in 3-D still takes 280 rows at a time.
_BLOCK_ELEMENTS = 2**22


# -- checking --------------------------------------------------------------------------------


def _rows(x: Any, name: str, width: int = 3, n: int | None = None) -> np.ndarray:
    a = as_rows(x, name, width, n)
    if a.shape[0] == 0:
        raise DMPError(f"{name}: expected at least one sample (row), got shape {a.shape}")
    return a


def _direction(v: Any, name: str) -> np.ndarray:
    """A unit vector from a finite, non-zero one (scaled first: no overflow or underflow)."""
    a = as_vector(v, name)
    s = float(np.max(np.abs(a)))
    if s == 0.0:
        raise DMPError(f"{name}: a direction must be non-zero, got {a.tolist()}")
    a = a / s
    return a / float(np.linalg.norm(a))


def _below(v: Any, name: str, high: float, interval: str, hint: str) -> float:
    """A finite real number in ``(0, high)``; ``interval`` spells that range for the message."""
    f = positive(v, name)
    if f >= high:
        raise DMPError(f"{name} must be a number in {interval}, got {show(v)}{hint}")
    return f


# -- geometry --------------------------------------------------------------------------------


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``Q ⊗ [0, v] ⊗ Q̄`` for each row of the unit quaternions ``q`` (T, 4): (T, 3)."""
    pure = np.concatenate([[0.0], v])
    return quat_mul(quat_mul(q, pure), quat_conj(q))[:, 1:]


def _angle_to(a: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Angles (rad, ``[0, pi]``) between the unit rows of ``a`` and the unit vector ``u``;
    ``atan2(|a x u|, a . u)`` is accurate near 0 and pi, where ``arccos`` is not."""
    out: np.ndarray = np.arctan2(np.linalg.norm(np.cross(a, u), axis=1), a @ u)
    return out


def _tilts(quat: np.ndarray, axis: Any, up: Any) -> np.ndarray:
    q = quat_normalize(quat)
    return _angle_to(_rotate(q, _direction(axis, "axis")), _direction(up, "up"))


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


# -- tilt ------------------------------------------------------------------------------------


def tool_tilt(quat: Any, axis: Any = (0.0, 0.0, 1.0), up: Any = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Angle between a tool axis and the world's up direction, sample by sample.

    Definition: with ``a_k = Q_k ⊗ [0, axis] ⊗ Q̄_k`` the tool axis in the world frame,
    ``tilt_k = ∠(a_k, up) = atan2(‖a_k × up‖, a_k · up)`` (``axis`` and ``up`` normalised).
    0 is upright, pi/2 horizontal, pi upside down.

    Parameters
    ----------
    quat : array_like, shape (T, 4)
        Tool orientations ``w, x, y, z`` (normalised here; sign flips do not matter).
    axis : array_like, shape (3,), default (0, 0, 1)
        The tool axis in the tool (body) frame, e.g. a bottle's axis from its bottom to its
        mouth; need not be unit.
    up : array_like, shape (3,), default (0, 0, 1)
        The world's up direction (against gravity); need not be unit.

    Returns
    -------
    ndarray, shape (T,)
        ``tilt_k`` in rad, in ``[0, pi]``.

    Raises
    ------
    DMPError
        ``quat`` is not (T, 4) with T >= 1, is not finite or has a zero row; ``axis`` or ``up``
        is zero or not a finite 3-vector.
    """
    return _tilts(as_quats(_rows(quat, "quat", 4), "quat"), axis, up)


# eq=False: the generated __eq__ would compare the arrays with ==, whose truth value numpy
# refuses; results compare by identity
@dataclass(frozen=True, eq=False)
class TransportTilt:
    """The tilt of a carried tool, from :func:`transport_tilt`.

    Parameters
    ----------
    tilt : ndarray, shape (T,)
        :func:`tool_tilt` at every sample (rad), read-only.
    transport : ndarray of bool, shape (T,)
        True where the tool point is more than ``distance`` from the goal (the transport
        band), read-only.
    max_tilt : float
        ``max(tilt[transport])`` (rad); ``nan`` when no sample is in the band.
    max_index : int or None
        The sample of ``max_tilt`` (the first, if several); None when no sample is in the band.
    """

    tilt: np.ndarray
    transport: np.ndarray
    max_tilt: float
    max_index: int | None


def transport_tilt(
    pos: Any,
    quat: Any,
    goal: Any,
    axis: Any = (0.0, 0.0, 1.0),
    distance: float = TRANSPORT_DISTANCE,
    up: Any = (0.0, 0.0, 1.0),
) -> TransportTilt:
    """How far a tool tilts from upright while it is carried to its goal (e.g. a bottle to
    the cup before the pour; paper, section VI).

    Definition: the transport band is the set of samples with ``‖p_k − goal‖ > distance``;
    ``max_tilt = max_{k in band} tilt_k`` with ``tilt_k`` from :func:`tool_tilt`. It is
    ``nan``, not 0, when the band is empty (the whole motion is within ``distance`` of the
    goal): nothing was carried, and ``nan`` fails every ``max_tilt < limit`` check instead of
    passing it.

    Parameters
    ----------
    pos : array_like, shape (T, 3)
        Tool point positions (m).
    quat : array_like, shape (T, 4)
        Tool orientations ``w, x, y, z`` (normalised here).
    goal : array_like, shape (3,)
        The goal position (m), e.g. the execution's ``g``.
    axis : array_like, shape (3,), default (0, 0, 1)
        The tool axis in the tool frame (need not be unit).
    distance : float, default TRANSPORT_DISTANCE
        Radius (m, > 0) of the ball around the goal that is not transport.
    up : array_like, shape (3,), default (0, 0, 1)
        The world's up direction (need not be unit).

    Returns
    -------
    TransportTilt
        The per-sample tilt, the transport mask, and the largest tilt in the band and where.

    Raises
    ------
    DMPError
        Wrong shapes (``quat`` must have one row per ``pos`` row), non-finite values, a zero
        ``axis``, ``up`` or quaternion, or ``distance`` not > 0.
    """
    p = _rows(pos, "pos")
    q = as_quats(quat, "quat", p.shape[0])
    g = as_vector(goal, "goal")
    d = positive(distance, "distance")
    tilt = _tilts(q, axis, up)
    band = np.linalg.norm(p - g, axis=1) > d
    if not np.any(band):
        return TransportTilt(_readonly(tilt), _readonly(band), math.nan, None)
    k = int(np.argmax(np.where(band, tilt, -1.0)))
    return TransportTilt(_readonly(tilt), _readonly(band), float(tilt[k]), k)


# -- spill -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class SpillReport:
    """Whether a pour spilled, from :func:`spill`.

    Parameters
    ----------
    spilled : bool
        True when at least one sample spills (``spill_samples > 0``).
    flow_samples : int
        Samples at which the liquid flows (tilt above ``critical``).
    spill_samples : int
        Flowing samples whose mouth is outside the cup's radius.
    first_spill_index : int or None
        The first spilling sample; None when nothing spills.
    max_tilt : float
        The largest tilt of the motion (rad).
    critical : float
        The critical tilt used (rad).
    """

    spilled: bool
    flow_samples: int
    spill_samples: int
    first_spill_index: int | None
    max_tilt: float
    critical: float


def _spill_inputs(
    pos: Any, quat: Any, cup: Any, cup_radius: Any, mouth_offset: Any, axis: Any, up: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Tilt (T,) and "mouth outside the cup" (T,) of the spill metrics."""
    p = _rows(pos, "pos")
    q = quat_normalize(as_quats(quat, "quat", p.shape[0]))
    c = as_vector(cup, "cup")
    r = positive(cup_radius, "cup_radius")
    m = as_vector(mouth_offset, "mouth_offset")
    u = _direction(up, "up")
    tilt = _angle_to(_rotate(q, _direction(axis, "axis")), u)
    d = p + _rotate(q, m) - c
    horizontal = d - np.outer(d @ u, u)
    return tilt, np.linalg.norm(horizontal, axis=1) > r


def _report(tilt: np.ndarray, outside: np.ndarray, critical: float) -> SpillReport:
    flow = tilt > critical
    spills = flow & outside
    n = int(np.count_nonzero(spills))
    first = int(np.argmax(spills)) if n else None
    return SpillReport(
        n > 0, int(np.count_nonzero(flow)), n, first, float(np.max(tilt)), float(critical)
    )


def spill(
    pos: Any,
    quat: Any,
    cup: Any,
    cup_radius: float,
    mouth_offset: Any,
    axis: Any = (0.0, 0.0, 1.0),
    critical: float = CRITICAL_TILT,
    up: Any = (0.0, 0.0, 1.0),
) -> SpillReport:
    """Whether a bottle carried along a motion spills: it pours while its mouth is not over the
    cup (paper, section VI: ``global`` pours into the cup, ``original`` and ``bio`` spill).

    Definition: the liquid flows at sample k when the bottle's tilt (:func:`tool_tilt` of
    ``axis``) exceeds the critical angle, ``tilt_k > critical``. The mouth is at
    ``m_k = p_k + Q_k ⊗ [0, mouth_offset] ⊗ Q̄_k``; its horizontal distance from the cup is
    ``h_k = ‖(I − u uᵀ)(m_k − cup)‖`` with ``u`` the unit ``up``. Sample k spills when it flows
    and ``h_k > cup_radius``. A coarse model: the stream is taken to fall straight down from the
    mouth, the mouth's height above the cup and the liquid's level are ignored.

    Parameters
    ----------
    pos : array_like, shape (T, 3)
        Tool point positions (m), e.g. the end effector holding the bottle.
    quat : array_like, shape (T, 4)
        Bottle orientations ``w, x, y, z`` (normalised here).
    cup : array_like, shape (3,)
        The cup's centre (m); only its horizontal position matters.
    cup_radius : float
        The cup's mouth radius (m, > 0).
    mouth_offset : array_like, shape (3,)
        The bottle's mouth relative to the tool point, in the tool frame (m).
    axis : array_like, shape (3,), default (0, 0, 1)
        The bottle's axis (bottom to mouth) in the tool frame (need not be unit).
    critical : float, default CRITICAL_TILT
        Tilt (rad, in ``(0, pi)``) beyond which the liquid flows.
    up : array_like, shape (3,), default (0, 0, 1)
        The world's up direction (need not be unit).

    Returns
    -------
    SpillReport
        Whether it spilled, the flowing and spilling sample counts, the first spill, the
        largest tilt.

    Raises
    ------
    DMPError
        Wrong shapes, non-finite values, a zero ``axis``, ``up`` or quaternion, ``cup_radius``
        not > 0, or ``critical`` outside ``(0, pi)``.
    """
    tilt, outside = _spill_inputs(pos, quat, cup, cup_radius, mouth_offset, axis, up)
    crit = _below(
        critical,
        "critical",
        math.pi,
        "(0, pi) rad",
        ": at pi no tilt flows (numpy.radians converts degrees)",
    )
    return _report(tilt, outside, crit)


def spill_at_angles(
    pos: Any,
    quat: Any,
    cup: Any,
    cup_radius: float,
    mouth_offset: Any,
    axis: Any = (0.0, 0.0, 1.0),
    angles_deg: Any = SPILL_ANGLES_DEG,
    up: Any = (0.0, 0.0, 1.0),
) -> dict[float, SpillReport]:
    """:func:`spill` at several critical angles (fill levels) at once, to show that a verdict
    does not depend on the one angle chosen.

    Definition: for each ``a`` in ``angles_deg``, ``spill(..., critical=radians(a))``.

    Parameters
    ----------
    pos : array_like, shape (T, 3)
        Tool point positions (m).
    quat : array_like, shape (T, 4)
        Bottle orientations ``w, x, y, z`` (normalised here).
    cup : array_like, shape (3,)
        The cup's centre (m).
    cup_radius : float
        The cup's mouth radius (m, > 0).
    mouth_offset : array_like, shape (3,)
        The bottle's mouth relative to the tool point, in the tool frame (m).
    axis : array_like, shape (3,), default (0, 0, 1)
        The bottle's axis in the tool frame (need not be unit).
    angles_deg : sequence of float, default SPILL_ANGLES_DEG
        Critical tilts in degrees, each in ``(0, 180)``; at least one.
    up : array_like, shape (3,), default (0, 0, 1)
        The world's up direction (need not be unit).

    Returns
    -------
    dict of float to SpillReport
        One report per angle, keyed by the angle as given (``report[75]`` for 75 degrees), in
        the order given.

    Raises
    ------
    DMPError
        As :func:`spill`, or ``angles_deg`` empty, not one-dimensional or with an angle outside
        ``(0, 180)``.
    """
    keys = list(angles_deg) if isinstance(angles_deg, (list, tuple)) else None
    a = as_array(angles_deg, "angles_deg")
    if a.ndim != 1 or a.size == 0:
        raise DMPError(
            f"angles_deg: expected a non-empty sequence of angles in degrees, got shape {a.shape}"
        )
    tilt, outside = _spill_inputs(pos, quat, cup, cup_radius, mouth_offset, axis, up)
    out: dict[float, SpillReport] = {}
    for k, deg in enumerate(a):
        if not (math.isfinite(deg) and 0.0 < deg < 180.0):
            raise DMPError(
                f"angles_deg[{k}] must be in (0, 180) degrees, got {float(deg)!r}: at 0 any "
                "tilt flows, at 180 none does"
            )
        key = keys[k] if keys is not None else float(deg)
        out[key] = _report(tilt, outside, math.radians(float(deg)))
    return out


# -- stroke gap ------------------------------------------------------------------------------


@dataclass(frozen=True)
class StrokeGap:
    """Where a stroke returns to itself and how wide it is open there, from :func:`stroke_gap`.

    Parameters
    ----------
    i, j : int
        The demonstration's sample indices of the return, ``i < j``.
    demo_gap : float
        ``‖d_i − d_j‖``, the demonstration's distance there (0 when it touches itself exactly).
    exec_gap : float
        ``‖e(i) − e(j)‖``, the execution's distance at the same phase.
    opening : float
        ``exec_gap − demo_gap``: how much wider (> 0) or narrower the execution is there.
    scale : float
        The demonstration's path length ``Σ ‖d_{k+1} − d_k‖``.
    relative : float
        ``opening / scale``.
    """

    i: int
    j: int
    demo_gap: float
    exec_gap: float
    opening: float
    scale: float
    relative: float


def _closest_pair(d: np.ndarray, arc: np.ndarray, sep: float) -> tuple[int, int, float]:
    """The pair ``i < j`` with ``arc[j] − arc[i] > sep`` of smallest distance (the first of
    equals, in row-major order), by blocks of rows so memory stays ``O(_BLOCK_ELEMENTS)``."""
    n = d.shape[0]
    block = max(1, _BLOCK_ELEMENTS // (n * d.shape[1]))
    # arc is non-decreasing: the rows with a partner are those before the last such row
    last = int(np.searchsorted(arc, arc[-1] - sep, side="left"))
    best = (0, n - 1, math.inf)
    for start in range(0, last, block):
        rows = np.arange(start, min(start + block, last))
        lo = int(np.searchsorted(arc, arc[rows[0]] + sep, side="right"))  # first partner
        diff = d[lo:][None, :, :] - d[rows][:, None, :]
        dist = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
        dist[arc[None, lo:] - arc[rows][:, None] <= sep] = np.inf
        flat = int(np.argmin(dist))
        r, c = divmod(flat, dist.shape[1])
        if dist[r, c] < best[2]:
            best = (int(rows[r]), lo + c, float(dist[r, c]))
    return best


def _stroke(x: Any, name: str, dims: int | None = None) -> np.ndarray:
    """A path ``(T, D)`` of any D (``dims`` when given)."""
    a = as_array(x, name)
    return as_samples(a, name, int(a.shape[0]) if a.ndim else 0, dims)


def _at_fraction(e: np.ndarray, k: int, n_demo: int) -> np.ndarray:
    """The execution at the demo's index fraction ``k / (n_demo − 1)``, linearly interpolated
    between its neighbouring samples."""
    s = k * (e.shape[0] - 1) / (n_demo - 1)
    lo = min(int(math.floor(s)), e.shape[0] - 2)
    w = s - lo
    out: np.ndarray = (1.0 - w) * e[lo] + w * e[lo + 1]
    return out


def stroke_gap(
    demo_positions: Any, exec_positions: Any, min_separation: float = MIN_SEPARATION
) -> StrokeGap:
    """How far an execution's stroke misses the point where the demonstrated stroke returns to
    itself (the "R" whose bowl closes on its stem; paper, section VI: ``bio`` leaves an
    unconnected line).

    Definition: with ``d_k`` the demonstration (T samples), ``s_k = Σ_{m<k} ‖d_{m+1} − d_m‖``
    its arc length and ``L = s_{T−1}`` its path length, ``(i, j)`` minimises ``‖d_i − d_j‖``
    over the pairs ``i < j`` with ``s_j − s_i > min_separation L``: the point where the stroke
    returns to itself (the first such pair when several are equally close). The execution is
    read at the same phase: ``e(k) = exec[k]`` when it has T samples too, otherwise linearly
    interpolated at the index fraction ``k / (T − 1)`` of its own samples (both uniformly
    sampled over the same motion, as rollouts are). Then ``demo_gap = ‖d_i − d_j‖``,
    ``exec_gap = ‖e(i) − e(j)‖``, ``opening = exec_gap − demo_gap`` (m) and
    ``relative = opening / L``. The path length is the scale, not a bounding box: it is
    unchanged by rotations, defined in any dimension, and ``relative = 0.03`` reads "the line is
    3 % of the stroke off". It is the demonstration's: ``relative`` compares the execution's
    opening with the demonstrated letter's size (a ``global`` execution scaled by ``s_g`` scales
    ``demo_gap`` by ``s_g`` too).

    All ``T²/2`` pairs are compared, in blocks of bounded memory (32 MB): a fraction of a second
    for a 5000-sample stroke.

    Parameters
    ----------
    demo_positions : array_like, shape (T, D)
        The demonstrated stroke (m), D >= 1 coordinates, T >= 2.
    exec_positions : array_like, shape (K, D)
        The execution of the same stroke (m), K >= 2; same D.
    min_separation : float, default MIN_SEPARATION
        Smallest path length between the pair, as a fraction of ``L``, in ``(0, 1)``.

    Returns
    -------
    StrokeGap
        The pair, both gaps, the opening, the scale and the relative opening.

    Raises
    ------
    DMPError
        Wrong shapes, fewer than 2 samples, non-finite values, a demonstration that does not
        move (``L = 0``), or ``min_separation`` outside ``(0, 1)``.
    """
    d = _stroke(demo_positions, "demo_positions")
    e = _stroke(exec_positions, "exec_positions", d.shape[1])
    for a, name in ((d, "demo_positions"), (e, "exec_positions")):
        if a.shape[0] < 2:
            raise DMPError(f"{name}: a stroke needs at least 2 samples, got {a.shape[0]}")
    frac = _below(
        min_separation, "min_separation", 1.0, "(0, 1)", " (a fraction of the path length)"
    )
    n = d.shape[0]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(d, axis=0), axis=1))])
    scale = float(arc[-1])
    if scale == 0.0:
        raise DMPError(
            "demo_positions: the demonstration does not move (path length 0); a stroke gap "
            "needs a stroke"
        )
    i, j, demo_gap = _closest_pair(d, arc, frac * scale)
    if e.shape[0] == n:
        exec_gap = float(np.linalg.norm(e[i] - e[j]))
    else:
        exec_gap = float(np.linalg.norm(_at_fraction(e, i, n) - _at_fraction(e, j, n)))
    opening = exec_gap - demo_gap
    return StrokeGap(i, j, demo_gap, exec_gap, opening, scale, opening / scale)


# -- early burst -----------------------------------------------------------------------------


@dataclass(frozen=True)
class EarlyBurst:
    """The speed peak early in a motion, from :func:`early_burst`.

    Parameters
    ----------
    index : int
        The sample of the early peak (the first, if several).
    time : float
        Its time from the motion's start, ``t[index] − t[0]`` (s).
    peak : float
        The early peak speed (units of ``vel``).
    ratio : float
        ``peak`` over the whole motion's peak speed, in ``[0, 1]``; ``nan`` when the motion
        never moves.
    """

    index: int
    time: float
    peak: float
    ratio: float


def early_burst(t: Any, vel: Any, fraction: float = EARLY_FRACTION) -> EarlyBurst:
    """The speed peak in the first part of a motion, and how it compares with the whole
    motion's (paper, section III: ``bio`` peaks early where the demonstration accelerates
    gently).

    Definition: the speed is ``v_k = ‖vel_k‖``; the early window is
    ``W = {k : t_k − t_0 <= fraction (t_{T−1} − t_0)}`` (a stamp within round-off of the
    window's end counts as inside). ``index = argmax_{k in W} v_k``, ``time = t_index − t_0``,
    ``peak = v_index`` and ``ratio = peak / max_k v_k``. A bell-shaped profile has its early
    peak at the window's end and a small ratio (minimum jerk: 0.41 for the first 20 %); a burst
    has its peak inside the window and a ratio near 1.

    Parameters
    ----------
    t : array_like, shape (T,)
        Strictly increasing time stamps (s), T >= 3.
    vel : array_like, shape (T, D)
        Velocities, any D >= 1 (linear m/s, angular rad/s, joint rad/s).
    fraction : float, default EARLY_FRACTION
        The window as a fraction of the duration, in ``(0, 1)``.

    Returns
    -------
    EarlyBurst
        Index, time, speed and ratio of the early peak.

    Raises
    ------
    DMPError
        Wrong shapes (one ``vel`` row per time stamp), non-finite values, time stamps not
        strictly increasing, or ``fraction`` outside ``(0, 1)``.
    """
    tt = as_times(t)
    v = np.linalg.norm(as_samples(vel, "vel", tt.shape[0]), axis=1)
    f = _below(fraction, "fraction", 1.0, "(0, 1)", " (a fraction of the motion's duration)")
    rel = tt - tt[0]
    window = rel <= (f + _WINDOW_ROUND_OFF) * rel[-1]
    k = int(np.argmax(np.where(window, v, -1.0)))
    whole = float(np.max(v))
    ratio = float(v[k]) / whole if whole > 0.0 else math.nan
    return EarlyBurst(k, float(rel[k]), float(v[k]), ratio)


# -- reach -----------------------------------------------------------------------------------


def reach_violations(pos: Any, base: Any, r_min: float, r_max: float) -> int:
    """Samples of a path out of an arm's reach, by a coarse spherical-shell model.

    Definition: the count of k with ``‖p_k − base‖ < r_min`` or ``‖p_k − base‖ > r_max``. A
    coarse check: a real workspace is not a shell (joint limits, the wrist's offset, the
    orientation asked for), so 0 does not prove a path feasible, it only rules out the plainly
    infeasible; :func:`dmpkit.clik.track` tracks a path on a robot model.

    Parameters
    ----------
    pos : array_like, shape (T, 3)
        Positions to reach (m), e.g. the wrist centre or the end effector.
    base : array_like, shape (3,)
        The shell's centre (m), e.g. the arm's shoulder.
    r_min : float
        Inner radius (m, >= 0): closer is inside the arm's own body.
    r_max : float
        Outer radius (m, > r_min): farther is beyond the stretched arm.

    Returns
    -------
    int
        Number of samples outside ``[r_min, r_max]``.

    Raises
    ------
    DMPError
        Wrong shapes, non-finite values, ``r_min < 0`` or ``r_max <= r_min``.
    """
    p = _rows(pos, "pos")
    b = as_vector(base, "base")
    lo, hi = non_negative(r_min, "r_min"), positive(r_max, "r_max")
    if hi <= lo:
        raise DMPError(
            f"r_max must be greater than r_min = {show(r_min)} (m), got {show(r_max)}; give the "
            "inner radius first"
        )
    r = np.linalg.norm(p - b, axis=1)
    return int(np.count_nonzero((r < lo) | (r > hi)))


# -- success rates ---------------------------------------------------------------------------


def wilson_interval(
    successes: int, n: int, confidence: float = WILSON_CONFIDENCE
) -> tuple[float, float]:
    """The Wilson score interval of a success rate (a binomial proportion), e.g. of pours that
    did not spill over repeated randomised trials.

    Definition: with ``p̂ = successes / n`` and ``z`` the standard normal quantile of
    ``(1 + confidence) / 2``,
    ``(p̂ + z²/2n ± z sqrt(p̂(1 − p̂)/n + z²/4n²)) / (1 + z²/n)``.
    Unlike the normal ("Wald") interval it stays in ``[0, 1]`` and does not shrink to a point at
    0 or n successes: its lower end is exactly 0 at 0 successes and its upper end exactly 1 at n.

    Parameters
    ----------
    successes : int
        Number of successes, ``0 <= successes <= n``.
    n : int
        Number of trials, ``n >= 1``.
    confidence : float, default WILSON_CONFIDENCE
        Confidence level, in ``(0, 1)``.

    Returns
    -------
    tuple of (float, float)
        The interval's lower and upper ends, ``0 <= lower <= p̂ <= upper <= 1``.

    Raises
    ------
    DMPError
        ``n`` not an integer >= 1 (no trial, no rate), ``successes`` not an integer in
        ``[0, n]``, or ``confidence`` outside ``(0, 1)``.
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or int(n) < 1:
        raise DMPError(
            f"n must be an integer >= 1 (the number of trials; no trial, no rate), got {show(n)}"
        )
    trials = int(n)
    k = integer(successes, "successes", 0, trials)
    c = _below(confidence, "confidence", 1.0, "(0, 1)", " (e.g. 0.95 for 95 %)")
    z = NormalDist().inv_cdf(0.5 + 0.5 * c)
    z2 = z * z
    p = k / trials
    denom = 1.0 + z2 / trials
    centre = (p + z2 / (2.0 * trials)) / denom
    half = z * math.sqrt(p * (1.0 - p) / trials + z2 / (4.0 * trials * trials)) / denom
    lower = 0.0 if k == 0 else max(0.0, centre - half)
    upper = 1.0 if k == trials else min(1.0, centre + half)
    return lower, upper
