"""Human-like demonstrations of the paper's scenarios, drawn at random for Monte-Carlo studies.

The paper's recorded demonstrations (Koutras & Doulgeri 2020, sections V and VI) are not
public. :func:`base_demo` builds the deterministic stand-in of each (the shipped
``dmpkit/data/<name>.npz``, written by ``scripts/make_demos.py``); :func:`generate` draws a
plausible other demonstration of the same task: the same start and goal poses and (up to a
jitter) the same duration, a randomly varied path, an asymmetric speed bell and a physiological
tremor, sized by :class:`Knobs`.

Construction (shared by both)
-----------------------------
Timing. Human point-to-point motions have bell-shaped speed profiles; minimum jerk (Flash &
Hogan 1985) gives the speed ``30 u^2 (1 - u)^2`` over the normalised time ``u``, peaking at the
middle. :func:`bell_progress` generalises it to ``u^(4a) (1 - u)^(4(1 - a))``, a Beta-shaped bell
that peaks at ``u = a`` and is minimum jerk at ``a = 1/2``; the path advances along its arc
length with that progress (:func:`along`), so the path speed is the bell itself.

``free`` (section V). A curved reach: the start-goal line plus an arch ``sin(pi u)`` and a small
S ``sin(2 pi u)``; orientation ``exp(r/2) Q0`` with ``r = s r_total + sin(pi s) c``, the short
rotation ``r_total`` from ``Q0`` to ``Q_g`` plus a bow ``c`` perpendicular to it.

``planar_r`` (section VI). The letter "R" in one stroke on the table: a cubic B-spline through
via points (:data:`R_VIA`; the bowl comes back to the stem, where the stroke meets itself), its
parameter advancing with the progress, so the pen slows in the turns. A real pen on a table is
never exactly planar: the height is ``z = R_GOAL_Z s + sum_k c_k sin(k pi s)``, a sub-millimetre
wobble (:data:`R_WOBBLE`) whose end is :data:`R_GOAL_Z` above the start. This is the one
departure from the scenario's poses: the paper's goal has ``z = 0`` like its start, and a
demonstration with exactly equal start and goal z cannot be encoded by ``original`` at all
(section III), while a real one can (then it fails at execution).

``pouring`` (section VI). A person keeps a bottle upright until it is over the glass. The total
rotation ``P = Q_g Q0^-1`` is split as ``P = S T`` (swing-twist): the twist ``T`` is a rotation
about the world vertical (yaw, which leaves the bottle's tilt unchanged) and the swing ``S`` a
rotation about a horizontal axis (the pour). The bottle is carried along a B-spline (a slight
lift, an arc over, a descent onto the glass) while it turns by ``T``, both ending at
:data:`POURING_APPROACH_END`; then it tilts by ``S``, above the glass, until the end.

Variations (:func:`generate` only): free space, smooth sine modes of the path parameter
perpendicular to the start-goal line; pouring, the same modes moving the approach's via points
(not the one above the glass, so the final descent stays vertical); the "R", an in-plane affine
change of the letter that keeps its start and goal (height across the start-goal chord, slant)
and smooth local bumps (bowl, top, leg) applied to its via points: a deformation of the plane
moves the two passes of the stem alike, so the bowl still meets the stem. Tremor: 8-12 Hz
sinusoids, tapered to zero at both ends; in the table plane only for the "R" (the table holds
the pen's height).

Randomness: ``numpy.random.default_rng(seed)`` only, every variate drawn in the same order
whatever the knobs (a knob scales its draws), so one seed with a knob set to 0 is the same
demonstration without that variation.

Positions are metres, quaternions ``w, x, y, z`` (scalar first, unit, sign-continuous), times
seconds from 0 at :data:`~dmpkit.scenarios.DEMO_RATE_HZ`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .._errors import DMPError
from .._validate import show
from ..quaternion import quat_conj, quat_mul
from ..scenarios import DEMO_RATE_HZ, SCENARIOS, Demonstration, Scenario

__all__ = [
    "ARC_GRID",
    "ARC_GRID_FINE",
    "POURING_APPROACH_END",
    "R_GOAL_Z",
    "KNOB_MAX",
    "R_OUT_OF_PLANE_MAX",
    "R_VIA",
    "R_WOBBLE",
    "R_WOBBLE_JITTER",
    "TREMOR_MIN_FRACTION",
    "TREMOR_TAPER",
    "Knobs",
    "along",
    "base_demo",
    "bell_progress",
    "bspline",
    "generate",
    "goal_position",
    "min_jerk",
    "rotate",
    "short_rotation",
    "swing_twist",
]

#: Points of the parameter grid on which :func:`along` measures a path's arc length, for
#: :func:`generate`: 20 000 chords place the samples within 1e-9 m of where the fine grid puts
#: them (measured on the pouring approach: 7e-10 m) in 3 ms instead of 33 ms.
ARC_GRID = 20_001
#: The grid of :func:`base_demo` (the shipped files were generated with it; kept so they stay
#: bit for bit the same).
ARC_GRID_FINE = 200_001

#: Via points of the "R" in the table plane (x right, y up as the writer sees it), metres: up
#: the stem, round the bowl, back to the stem (at x = -4 mm the rounded curve touches the stem,
#: 1.8 mm from its first pass), out along the leg. The first and last are the scenario's start
#: and goal.
R_VIA = (
    (0.000, 0.590),  # start: foot of the stem
    (0.000, 0.625),
    (-0.001, 0.665),
    (0.000, 0.700),  # up the stem
    (0.001, 0.722),
    (0.004, 0.727),  # top-left turn
    (0.030, 0.727),
    (0.060, 0.724),
    (0.080, 0.711),
    (0.086, 0.690),  # round the bowl
    (0.076, 0.670),
    (0.050, 0.660),
    (0.016, 0.657),
    (-0.004, 0.657),  # back at the stem
    (0.008, 0.652),  # turn into the leg
    (0.040, 0.634),
    (0.070, 0.615),
    (0.100, 0.600),  # end of the leg
)
#: Height of the "R"'s goal above its start (m). Larger than ``original``'s refusal threshold
#: (``ORIGINAL_REFUSE_REL`` = 1e-6 of the 0.1 m start-goal distance, 0.1 um) by 5000x, and of
#: the size by which a pen's height on a sheet on a table varies over 10 cm (a sheet is 0.1 mm
#: thick, a table is flat to a few tenths of a millimetre): a real, encodable demonstration.
R_GOAL_Z = 0.5e-3
#: The "R"'s out-of-plane wobble ``sum_k c_k sin(k pi s)``: ``(k, c_k)`` with ``c_k`` in m, low
#: orders only (the pen's height drifts over the stroke, it does not vibrate), 0.3 mm in all.
R_WOBBLE = ((1, 0.18e-3), (2, -0.08e-3), (3, 0.04e-3))
#: Default scale (m) of the random part of each wobble coefficient (``Knobs.out_of_plane``).
R_WOBBLE_JITTER = 0.02e-3
# Standard normal draws are clipped here (3 sigma): no rare draw folds a path onto itself.
_CLIP = 3.0
#: Bound on ``|z|`` of a generated "R" with the default knobs (m): the goal's height, the
#: wobble's coefficients and each random coefficient at its clip (three standard deviations):
#: 0.98 mm, under a millimetre (the base letter's: 0.62 mm).
R_OUT_OF_PLANE_MAX = (
    R_GOAL_Z + sum(abs(c) for _, c in R_WOBBLE) + _CLIP * len(R_WOBBLE) * R_WOBBLE_JITTER
)

#: Seconds after the pouring start at which the bottle is over the glass (scaled with the
#: duration jitter); the tilt to pour takes the remaining 2.73 s of the paper's 9.63 s.
POURING_APPROACH_END = 6.9

#: Duration (s) of the raised-cosine-like (minimum-jerk) taper of the tremor at each end:
#: five periods of a 10 Hz tremor, so the taper hardly widens its band, and the demonstration
#: starts and ends at rest (the taper's value, slope and curvature vanish at the ends).
TREMOR_TAPER = 0.5
#: The tremor's peak is drawn uniformly in ``[TREMOR_MIN_FRACTION, 1] * knobs.tremor``.
TREMOR_MIN_FRACTION = 0.5

# Sine modes of the free-space and pouring path variation (orders 1..3: smooth, one to three
# bends over the motion).
_MODES = 3
# Sinusoids per axis of the tremor: enough for a band-like, non-periodic signal.
_TREMOR_SINES = 4
# The "R"'s local bumps: centres (m, table plane), width (m) and size (relative to
# curvature x start-goal distance). Centred on the bowl, the top of the stem and the leg, 6-7 cm
# from where the bowl meets the stem (weight < 3 % there), so the bowl stays closed.
_R_BUMPS = ((0.060, 0.690), (0.020, 0.725), (0.060, 0.625))
_R_BUMP_WIDTH = 0.025
_R_BUMP_SIZE = 0.5
# The free-space reach's designed arch and S (m), and the wrist's bow (rad).
_FREE_ARCH = (0.0, -0.08, 0.1)
_FREE_S = (0.03, 0.02, -0.02)
_FREE_BOW = 0.3
# The pouring approach's inner via points (m): a slight lift, an arc over, down to the glass.
_POURING_VIA = (
    (-0.06, 0.655, 0.405),  # lift a little
    (0.03, 0.625, 0.425),
    (0.14, 0.555, 0.37),  # over, in an arc
    (0.23, 0.48, 0.24),
    (0.262, 0.44, 0.15),  # above the glass: the descent onto it is vertical
)
_E_Z = np.array([0.0, 0.0, 1.0])


#: The largest size of each variation :class:`Knobs` accepts, beyond which a generated motion
#: is no longer a demonstration a person would give: path variations of the start-goal distance
#: itself (the path folds), a tremor of a centimetre (a shaking hand, not a tremor), a bow of a
#: quarter turn off the demonstrated turn, an out-of-plane wobble of a millimetre (the pen leaves
#: the paper) and tremor frequencies above half the sampling rate (aliased, not sampled).
KNOB_MAX = {
    "curvature": 1.0,
    "tremor": 1e-2,
    "orientation_bow": math.pi / 2,
    "out_of_plane": 1e-3,
    "tremor_band": DEMO_RATE_HZ / 2,
}


@dataclass(frozen=True)
class Knobs:
    """Sizes of the random variations of :func:`generate` (all zero: :meth:`off`).

    Parameters
    ----------
    curvature : float, default 0.10
        Scale of the smooth path variations relative to the start-goal distance (each mode's
        amplitude is ``curvature * distance * N(0, 1) / k``, the draws clipped at 3). Hand paths
        between two points are nearly, not exactly, straight and differ between people and
        repetitions by some percent of the reach: 0.10 moves the middle of the path by about a
        tenth of the start-goal distance (5 cm for the reach, 1 cm for the letter), visibly
        another demonstration without folding the path.
    asymmetry : tuple of (float, float), default (0.40, 0.55)
        Range of the time of peak speed, as a fraction of the duration (drawn uniformly).
        Human reaches tend to peak a little before the middle, the deceleration lasting longer
        when the ending is precise (a glass, a pen stroke); the range keeps minimum jerk's 50 %
        (Flash & Hogan 1985) inside and leans early. Must lie in ``(0.25, 0.75)``: the speed
        bell's exponents stay above 1, so speed and acceleration vanish at both ends.
    tremor : float, default 0.2e-3
        Largest displacement of the physiological tremor (m); its peak is drawn in
        ``[TREMOR_MIN_FRACTION, 1]`` of this: 0.1-0.2 mm, the order of the physiological
        tremor of a healthy hand holding a tool (small against the motion's centimetres, large
        against a robot's encoder resolution).
    tremor_band : tuple of (float, float), default (8.0, 12.0)
        Frequency band (Hz) of the tremor's sinusoids: the physiological tremor's 8-12 Hz.
    duration_jitter : float, default 0.05
        Relative jitter of the duration, drawn uniformly in ``[-1, 1]`` times this: a person
        repeats a practised motion with a few percent of variation in its duration.
    orientation_bow : float, default 0.15
        Scale (rad) of the random bow of the orientation path away from the single-axis turn
        (free space: of the whole turn; pouring: of the tilt, never of the upright transport).
        About 9 degrees, a visible difference between demonstrations of the 120 degree (free
        space) and 105 degree (tilt) turns; the angular speed then dips by at most 4 % of its
        peak (one dominant bell, measured over 400 seeds), while at 0.3 rad a quarter of the
        seeds bend it into two humps (dips up to 23 %).
    out_of_plane : float, default R_WOBBLE_JITTER (0.02e-3)
        Scale (m) of the random part of each coefficient of the "R"'s out-of-plane wobble (on
        top of :data:`R_WOBBLE`): the pen's height differs by tens of micrometres from one
        writing to the next on the same table; with it the letter stays within
        :data:`R_OUT_OF_PLANE_MAX` of the table.

    Raises
    ------
    DMPError
        A negative or non-finite size, a size above its :data:`KNOB_MAX`, an ``asymmetry``
        range outside ``(0.25, 0.75)`` or reversed, or a ``tremor_band`` not
        ``0 < low <= high <= DEMO_RATE_HZ / 2``.
    """

    curvature: float = 0.10
    asymmetry: tuple[float, float] = (0.40, 0.55)
    tremor: float = 0.2e-3
    tremor_band: tuple[float, float] = (8.0, 12.0)
    duration_jitter: float = 0.05
    orientation_bow: float = 0.15
    out_of_plane: float = R_WOBBLE_JITTER

    def __post_init__(self) -> None:
        for name in ("curvature", "tremor", "duration_jitter", "orientation_bow", "out_of_plane"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise DMPError(f"Knobs.{name} must be a finite number >= 0, got {show(v)}")
            if name in KNOB_MAX and v > KNOB_MAX[name]:
                raise DMPError(
                    f"Knobs.{name} must be at most {KNOB_MAX[name]:g} (KNOB_MAX: beyond it the "
                    f"motion is not a demonstration a person would give), got {show(v)}"
                )
        if self.duration_jitter >= 1.0:
            raise DMPError(
                f"Knobs.duration_jitter must be < 1 (a relative jitter), got "
                f"{show(self.duration_jitter)}"
            )
        lo, hi = _pair(self.asymmetry, "asymmetry")
        if not 0.25 < lo <= hi < 0.75:
            raise DMPError(
                f"Knobs.asymmetry must be a range (low, high) with 0.25 < low <= high < 0.75 (the "
                f"time of peak speed as a fraction of the duration), got {show(self.asymmetry)}"
            )
        lo, hi = _pair(self.tremor_band, "tremor_band")
        if not 0.0 < lo <= hi <= KNOB_MAX["tremor_band"]:
            raise DMPError(
                f"Knobs.tremor_band must be (low, high) in Hz with 0 < low <= high <= "
                f"{KNOB_MAX['tremor_band']:g} (half the sampling rate), got "
                f"{show(self.tremor_band)}"
            )

    @classmethod
    def off(cls) -> Knobs:
        """Every variation off: :func:`generate` then gives the base demonstration.

        Returns
        -------
        Knobs
            Zero sizes, the peak speed at half the duration (minimum jerk).
        """
        return cls(
            curvature=0.0,
            asymmetry=(0.5, 0.5),
            tremor=0.0,
            duration_jitter=0.0,
            orientation_bow=0.0,
            out_of_plane=0.0,
        )


def _pair(v: object, name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in v)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise DMPError(f"Knobs.{name} must be a pair of numbers, got {show(v)}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise DMPError(f"Knobs.{name} must be finite, got {show(v)}")
    return lo, hi


# -- building blocks -------------------------------------------------------------------------


def min_jerk(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress ``10u^3 - 15u^4 + 6u^5`` (Flash & Hogan 1985).

    Parameters
    ----------
    u : ndarray
        Normalised time; clipped to ``[0, 1]`` (0 before, 1 after).

    Returns
    -------
    ndarray
        The progress, same shape as ``u``, from 0 to 1; its slope and curvature vanish at both
        ends (rest).
    """
    u = np.clip(u, 0.0, 1.0)
    out: np.ndarray = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
    return out


def bell_progress(u: np.ndarray, peak: float) -> np.ndarray:
    """Progress whose rate is a Beta-shaped bell ``u^(4 peak) (1 - u)^(4 (1 - peak))``.

    At ``peak = 1/2`` this is minimum jerk (:func:`min_jerk`, computed in closed form); otherwise
    the bell is integrated with the trapezoid rule over the given samples and normalised, so the
    progress is exactly 0 at ``u = 0`` and 1 at ``u = 1``. The rate peaks at ``u = peak``.

    Parameters
    ----------
    u : ndarray, shape (T,)
        Non-decreasing normalised times covering ``[0, 1]`` (clipped to it), e.g. ``t / t[-1]``.
    peak : float
        Where the rate peaks, in ``(0.25, 0.75)`` (exponents above 1: rate and its slope vanish
        at both ends).

    Returns
    -------
    ndarray, shape (T,)
        The progress, from 0 to 1.
    """
    if peak == 0.5:
        return min_jerk(u)
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    rate = u ** (4.0 * peak) * (1.0 - u) ** (4.0 * (1.0 - peak))
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(u))])
    out: np.ndarray = cum / cum[-1]
    return out


def bspline(points: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Uniform cubic B-spline from the first to the last of ``points`` at parameter ``s``.

    Phantom end points ``2 P_0 - P_1`` and ``2 P_last - P_last-1`` make the curve start at
    ``P_0`` and end at ``P_last`` with zero curvature there; inner points are control points
    (the curve passes near them, rounding the corners). C2: continuous acceleration.

    Parameters
    ----------
    points : ndarray, shape (m, D)
        Control points, ``m >= 2``.
    s : ndarray, shape (T,)
        Parameters in ``[0, 1]``.

    Returns
    -------
    ndarray, shape (T, D)
        Points of the curve.
    """
    p = np.asarray(points, dtype=np.float64)
    p = np.vstack([2 * p[0] - p[1], p, 2 * p[-1] - p[-2]])
    n_seg = p.shape[0] - 3
    x = np.asarray(s) * n_seg
    i = np.minimum(np.floor(x).astype(int), n_seg - 1)
    u = (x - i)[:, None]
    basis = (
        (1 - u) ** 3 / 6,
        (3 * u**3 - 6 * u**2 + 4) / 6,
        (-3 * u**3 + 3 * u**2 + 3 * u + 1) / 6,
        u**3 / 6,
    )
    out: np.ndarray = sum(b * p[i + j] for j, b in enumerate(basis))
    return out


def along(
    curve: Callable[[np.ndarray], np.ndarray], s: np.ndarray, grid: int = ARC_GRID
) -> np.ndarray:
    """Points of ``curve`` at arc-length fractions ``s``: with ``s`` a progress (e.g.
    :func:`bell_progress`), the path speed is exactly that progress's rate times the length.

    Parameters
    ----------
    curve : callable
        ``curve(u)`` maps parameters ``u`` (shape (G,), in ``[0, 1]``) to points (G, D).
    s : ndarray, shape (T,)
        Arc-length fractions in ``[0, 1]``.
    grid : int, default ARC_GRID
        Parameter samples on which the arc length is measured (chords).

    Returns
    -------
    ndarray, shape (T, D)
        ``curve`` at the parameters whose arc length is ``s`` times the total.
    """
    u = np.linspace(0.0, 1.0, grid)
    p = curve(u)
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    return curve(np.interp(np.asarray(s) * length[-1], length, u))


def _quat_exp_rows(r: np.ndarray) -> np.ndarray:
    """``exp(r_k) = [cos|r_k|, sin|r_k| r_k/|r_k|]`` for every row of ``r`` (T, 3) (math.md §1)."""
    n = np.linalg.norm(r, axis=1)
    safe = np.where(n > 0.0, n, 1.0)[:, None]
    out = np.empty((r.shape[0], 4))
    out[:, 0] = np.cos(n)
    out[:, 1:] = np.sin(n)[:, None] * r / safe
    return out


def _rotation_vector(q: np.ndarray) -> np.ndarray:
    """``2 log(q)`` of one unit quaternion (math.md §1)."""
    n = float(np.linalg.norm(q[1:]))
    if n == 0.0:
        return np.zeros(3)
    half: np.ndarray = math.atan2(n, float(q[0])) * q[1:] / n
    return 2.0 * half


def short_rotation(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """World-frame rotation vector ``r`` with ``exp(r/2) Q0 = +-Q1`` and ``|r| <= pi``.

    Parameters
    ----------
    q0, q1 : ndarray, shape (4,)
        Unit quaternions ``w, x, y, z``.

    Returns
    -------
    ndarray, shape (3,)
        The shortest rotation from ``q0`` to ``q1``, as a rotation vector (rad).
    """
    p = quat_mul(q1, quat_conj(q0))
    return _rotation_vector(p if p[0] >= 0 else -p)


def rotate(q0: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``exp(r_k/2) Q0`` for every row ``r_k`` of ``r``.

    Parameters
    ----------
    q0 : ndarray, shape (4,)
        Unit quaternion ``w, x, y, z``.
    r : ndarray, shape (T, 3)
        World-frame rotation vectors (rad).

    Returns
    -------
    ndarray, shape (T, 4)
        Unit quaternions, sign-continuous when ``r`` is continuous.
    """
    return quat_mul(_quat_exp_rows(0.5 * np.asarray(r, dtype=np.float64)), q0)


def swing_twist(
    q0: np.ndarray, q1: np.ndarray, axis: np.ndarray = _E_Z
) -> tuple[np.ndarray, np.ndarray]:
    """Split the short rotation from ``q0`` to ``q1`` into a twist about ``axis``, then a swing
    about an axis perpendicular to it: ``P = Q1 Q0^-1 = S T`` (world frame, ``T`` first).

    With ``P = [w, v]`` (``w >= 0``) and ``a`` the unit axis, ``T = [w, (v.a) a] / |.|`` is the
    part of ``P`` about ``a`` and ``S = P T^-1`` the rest, whose axis is perpendicular to ``a``.
    About the vertical: ``T`` turns a carried bottle about the vertical (yaw) without tilting
    it, ``S`` tilts it.

    Parameters
    ----------
    q0, q1 : ndarray, shape (4,)
        Unit quaternions ``w, x, y, z``.
    axis : ndarray, shape (3,), default e_z
        The twist axis (world frame; normalised here).

    Returns
    -------
    tuple of (ndarray, ndarray)
        Rotation vectors (rad, shape (3,)) of the twist (along ``axis``, ``|.| <= pi``) and of
        the swing (perpendicular to ``axis``), with ``exp(r_s/2) exp(r_t/2) Q0 = +-Q1``.

    Raises
    ------
    DMPError
        ``P`` is a half turn about an axis perpendicular to ``axis`` (the twist is undefined).
    """
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    p = quat_mul(q1, quat_conj(q0))
    p = p if p[0] >= 0 else -p
    twist = np.concatenate([[p[0]], float(p[1:] @ a) * a])
    n = float(np.linalg.norm(twist))
    if n < 1e-12:
        raise DMPError(
            "swing_twist: the rotation is a half turn about an axis perpendicular to the twist "
            "axis; its twist is undefined"
        )
    twist = twist / n
    swing = quat_mul(p, quat_conj(twist))
    swing = swing if swing[0] >= 0 else -swing
    return _rotation_vector(twist), _rotation_vector(swing)


def _unit(v: np.ndarray) -> np.ndarray:
    out: np.ndarray = v / np.linalg.norm(v)
    return out


def _perpendicular_pair(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to ``d`` and each other, the first horizontal
    (``d x e_z``) when ``d`` is not vertical."""
    e1 = np.cross(d, _E_Z)
    if np.linalg.norm(e1) < 1e-9 * np.linalg.norm(d):
        e1 = np.cross(d, [1.0, 0.0, 0.0])
    e1 = _unit(e1)
    return e1, _unit(np.cross(_unit(d), e1))


def goal_position(name: str) -> np.ndarray:
    """Where a demonstration of scenario ``name`` ends (m): the scenario's ``demo_goal``, raised
    by :data:`R_GOAL_Z` for ``planar_r`` (a real pen is never exactly on the table's plane).

    Parameters
    ----------
    name : {"free", "planar_r", "pouring"}
        The scenario.

    Returns
    -------
    ndarray, shape (3,)
        The demonstration's last position.

    Raises
    ------
    DMPError
        Unknown scenario.
    """
    g = _scenario(name).demo_goal.copy()
    if name == "planar_r":
        g[2] += R_GOAL_Z
    return g


# -- random draws ----------------------------------------------------------------------------


@dataclass(frozen=True)
class _Draws:
    """Every variate of one demonstration, standardised (knobs scale them)."""

    duration: float  # U(-1, 1)
    peak: float  # U(0, 1)
    tilt_peak: float  # U(0, 1)
    path: np.ndarray  # (_MODES, 2) N(0, 1): modes x directions perpendicular to the chord
    shape: np.ndarray  # (2,) N(0, 1): the R's height and slant
    bumps: np.ndarray  # (len(_R_BUMPS), 2) N(0, 1): the R's local bumps
    bow: np.ndarray  # (2,) N(0, 1)
    wobble: np.ndarray  # (len(R_WOBBLE),) N(0, 1)
    tremor_freq: np.ndarray  # (3, _TREMOR_SINES) U(0, 1)
    tremor_phase: np.ndarray  # (3, _TREMOR_SINES) U(0, 1)
    tremor_weight: np.ndarray  # (3, _TREMOR_SINES) N(0, 1)
    tremor_size: float  # U(0, 1)

    @classmethod
    def draw(cls, rng: np.random.Generator) -> _Draws:
        def normal(*shape: int) -> np.ndarray:
            return np.clip(rng.standard_normal(shape), -_CLIP, _CLIP)

        return cls(
            duration=float(rng.uniform(-1.0, 1.0)),
            peak=float(rng.uniform()),
            tilt_peak=float(rng.uniform()),
            path=normal(_MODES, 2),
            shape=normal(2),
            bumps=normal(len(_R_BUMPS), 2),
            bow=normal(2),
            wobble=normal(len(R_WOBBLE)),
            tremor_freq=rng.uniform(size=(3, _TREMOR_SINES)),
            tremor_phase=rng.uniform(size=(3, _TREMOR_SINES)),
            tremor_weight=normal(3, _TREMOR_SINES),
            tremor_size=float(rng.uniform()),
        )

    @classmethod
    def zero(cls) -> _Draws:
        z = np.zeros
        return cls(
            0.0,
            0.5,
            0.5,
            z((_MODES, 2)),
            z(2),
            z((len(_R_BUMPS), 2)),
            z(2),
            z(len(R_WOBBLE)),
            z((3, _TREMOR_SINES)),
            z((3, _TREMOR_SINES)),
            z((3, _TREMOR_SINES)),
            0.0,
        )


def _peak(knobs: Knobs, unit: float) -> float:
    lo, hi = knobs.asymmetry
    return lo if lo == hi else lo + (hi - lo) * unit


# -- the scenarios ---------------------------------------------------------------------------


def _scenario(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise DMPError(f"unknown scenario {show(name)}; choose one of {sorted(SCENARIOS)}")
    return SCENARIOS[name]


def _modes(u: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """``sum_k coef_k sin(k pi u) / k`` (T, C) for ``coef`` (K, C): zero at ``u = 0`` and 1."""
    k = np.arange(1, coef.shape[0] + 1)
    out: np.ndarray = np.sin(np.pi * np.outer(u, k)) @ (coef / k[:, None])
    return out


def _free(
    sc: Scenario, t: np.ndarray, u: np.ndarray, d: _Draws, knobs: Knobs, grid: int
) -> tuple[np.ndarray, np.ndarray]:
    a, b = sc.demo_start, sc.demo_goal
    arch, s_curve = np.array(_FREE_ARCH), np.array(_FREE_S)
    e1, e2 = _perpendicular_pair(b - a)
    size = knobs.curvature * float(np.linalg.norm(b - a))
    coef = size * (d.path[:, :1] * e1 + d.path[:, 1:] * e2)  # (K, 3)

    def curve(v: np.ndarray) -> np.ndarray:
        w = v[:, None]
        base: np.ndarray = (
            a + w * (b - a) + np.sin(np.pi * w) * arch + np.sin(2 * np.pi * w) * s_curve
        )
        return base + _modes(v, coef) if size > 0.0 else base

    s = bell_progress(u, _peak(knobs, d.peak))
    pos = along(curve, s, grid)
    r_total = short_rotation(sc.demo_q_start, sc.demo_q_goal)
    side = np.cross(r_total, _E_Z)
    c = _FREE_BOW * side / np.linalg.norm(side)  # the designed bow: sideways of the turn
    if knobs.orientation_bow > 0.0:
        f1, f2 = _perpendicular_pair(r_total)
        c = c + knobs.orientation_bow * (d.bow[0] * f1 + d.bow[1] * f2)
    r = s[:, None] * r_total + np.sin(np.pi * s)[:, None] * c
    return pos, rotate(sc.demo_q_start, r)


def _planar_r(
    sc: Scenario, t: np.ndarray, u: np.ndarray, d: _Draws, knobs: Knobs, grid: int
) -> tuple[np.ndarray, np.ndarray]:
    via = np.array(R_VIA, dtype=np.float64)
    p0, p1 = via[0], via[-1]
    size = knobs.curvature * float(np.linalg.norm(p1 - p0))
    if size > 0.0:
        # An affine map of the plane fixing the start and the goal: stretch across the chord
        # (the letter's height) and shear along it (its slant); B-splines are affine-invariant,
        # so the letter is mapped as a whole and its bowl still meets its stem.
        c = _unit(p1 - p0)
        n = np.array([-c[1], c[0]])
        stretch, slant = knobs.curvature * d.shape
        m = np.eye(2) + stretch * np.outer(n, n) + slant * np.outer(c, n)
        moved = p0 + (via - p0) @ m.T
        # Smooth local bumps (a deformation field of the plane) on the inner via points.
        centres = np.array(_R_BUMPS)
        w = np.exp(
            -0.5 * np.sum((via[:, None, :] - centres) ** 2, axis=2) / _R_BUMP_WIDTH**2
        )  # (m, bumps)
        moved = moved + _R_BUMP_SIZE * size * (w @ d.bumps)
        via = np.vstack([p0, moved[1:-1], p1])
    s = bell_progress(u, _peak(knobs, d.peak))
    xy = bspline(via, s)
    wobble = np.array([c for _, c in R_WOBBLE]) + knobs.out_of_plane * d.wobble
    orders = np.array([k for k, _ in R_WOBBLE], dtype=np.float64)
    z = R_GOAL_Z * s + np.sin(np.pi * np.outer(s, orders)) @ wobble
    pos = np.column_stack([xy, z])
    return pos, np.tile(sc.demo_q_start, (t.shape[0], 1))


def _pouring(
    sc: Scenario, t: np.ndarray, u: np.ndarray, d: _Draws, knobs: Knobs, grid: int
) -> tuple[np.ndarray, np.ndarray]:
    a, b = sc.demo_start, sc.demo_goal
    inner = np.array(_POURING_VIA)
    size = knobs.curvature * float(np.linalg.norm(b - a))
    if size > 0.0:
        # The sine modes sampled at the via points (their index fraction), the one above the
        # glass at fraction 1 (not moved): the variation is smooth along the path and the
        # bottle still comes down onto the glass vertically.
        e1, e2 = _perpendicular_pair(b - a)
        coef = size * (d.path[:, :1] * e1 + d.path[:, 1:] * e2)
        inner = inner + _modes(np.arange(1, len(inner) + 1) / len(inner), coef)
    via = np.vstack([a, inner, b])
    t_end = float(t[-1])
    t_approach = POURING_APPROACH_END * (t_end / sc.demo_duration)
    s_move = bell_progress(np.minimum(t / t_approach, 1.0), _peak(knobs, d.peak))
    pos = along(lambda v: bspline(via, v), s_move, grid)
    # Upright while carried: the twist (yaw about the vertical) goes with the transport, the
    # swing (the tilt) starts over the glass.
    r_twist, r_swing = swing_twist(sc.demo_q_start, sc.demo_q_goal)
    tilt_u = np.maximum(t - t_approach, 0.0) / (t_end - t_approach)
    s_tilt = bell_progress(tilt_u, _peak(knobs, d.tilt_peak))
    f1, f2 = _perpendicular_pair(r_swing)
    c = knobs.orientation_bow * (d.bow[0] * f1 + d.bow[1] * f2)
    r = s_tilt[:, None] * r_swing + np.sin(np.pi * s_tilt)[:, None] * c
    yaw = rotate(sc.demo_q_start, s_move[:, None] * r_twist)
    return pos, quat_mul(_quat_exp_rows(0.5 * r), yaw)


_MAKERS = {"free": _free, "planar_r": _planar_r, "pouring": _pouring}


def _tremor(t: np.ndarray, d: _Draws, knobs: Knobs, planar: bool) -> np.ndarray:
    """Band-limited tremor (T, 3), tapered to rest at both ends, peak norm drawn in
    ``[TREMOR_MIN_FRACTION, 1] * knobs.tremor``."""
    lo, hi = knobs.tremor_band
    freq = lo + (hi - lo) * d.tremor_freq  # (3, K) Hz
    phase = 2.0 * np.pi * d.tremor_phase
    sig: np.ndarray = np.einsum(
        "tak,ak->ta", np.sin(2.0 * np.pi * t[:, None, None] * freq + phase), d.tremor_weight
    )
    if planar:
        sig[:, 2] = 0.0  # the table holds the pen's height
    taper = min_jerk(t / TREMOR_TAPER) * min_jerk((t[-1] - t) / TREMOR_TAPER)
    sig *= taper[:, None]
    peak = float(np.max(np.linalg.norm(sig, axis=1)))
    if peak == 0.0:
        return sig
    size = knobs.tremor * (TREMOR_MIN_FRACTION + (1.0 - TREMOR_MIN_FRACTION) * d.tremor_size)
    out: np.ndarray = sig * (size / peak)
    return out


def _build(name: str, d: _Draws, knobs: Knobs, grid: int) -> Demonstration:
    sc = _scenario(name)
    n = int(round(sc.demo_duration * (1.0 + knobs.duration_jitter * d.duration) * DEMO_RATE_HZ))
    t = np.arange(n + 1) / DEMO_RATE_HZ
    pos, quat = _MAKERS[name](sc, t, t / t[-1], d, knobs, grid)
    if knobs.tremor > 0.0:
        pos = pos + _tremor(t, d, knobs, planar=name == "planar_r")
    return Demonstration(t, pos, quat)


def base_demo(name: str) -> Demonstration:
    """The deterministic demonstration of scenario ``name``: what ``scripts/make_demos.py``
    ships in ``dmpkit/data`` (before its float32 rounding).

    Parameters
    ----------
    name : {"free", "planar_r", "pouring"}
        The scenario.

    Returns
    -------
    Demonstration
        float64 ``t`` (T,), ``pos`` (T, 3), ``quat`` (T, 4) ``w, x, y, z``, over the scenario's
        duration at :data:`~dmpkit.scenarios.DEMO_RATE_HZ`, from its start pose to its goal pose
        (:func:`goal_position` for the position).

    Raises
    ------
    DMPError
        Unknown scenario.
    """
    return _build(name, _Draws.zero(), Knobs.off(), ARC_GRID_FINE)


def generate(name: str, seed: int, knobs: Knobs = Knobs()) -> Demonstration:  # noqa: B008
    """A random human-like demonstration of scenario ``name``.

    It starts at the scenario's ``demo_start`` / ``demo_q_start`` and ends at
    :func:`goal_position` / ``demo_q_goal`` (to round-off), at rest at both ends (speed and
    acceleration 0), sampled at :data:`~dmpkit.scenarios.DEMO_RATE_HZ` over the scenario's
    duration times ``1 + duration_jitter * U(-1, 1)``. Its path is the scenario's base path
    (:func:`base_demo`) varied smoothly, its speed an asymmetric bell, plus tremor (see the
    module's description). Pouring stays upright (yaw only) until over the glass. The same
    ``(name, seed, knobs)`` gives bit-identical arrays.

    Parameters
    ----------
    name : {"free", "planar_r", "pouring"}
        The scenario.
    seed : int
        Seed of ``numpy.random.default_rng``.
    knobs : Knobs, default Knobs()
        Sizes of the variations (:meth:`Knobs.off`: the base demonstration).

    Returns
    -------
    Demonstration
        float64 ``t`` (T,) seconds from 0, ``pos`` (T, 3) m, ``quat`` (T, 4) ``w, x, y, z``
        (unit, sign-continuous).

    Raises
    ------
    DMPError
        Unknown scenario, a seed that is not an integer >= 0, or ``knobs`` not a
        :class:`Knobs`.
    """
    if not isinstance(knobs, Knobs):
        raise DMPError(f"knobs must be a dmpkit.study.generator.Knobs, got {show(knobs)}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise DMPError(f"seed must be an integer >= 0, got {show(seed)}")
    d = _Draws.draw(np.random.default_rng(seed))
    return _build(name, d, knobs, ARC_GRID)
