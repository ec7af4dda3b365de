"""Verdicts that do not hang on one start configuration or one robot placement.

A verdict from one arbitrary start says as much about that start as about the DMP: a 7-joint
arm reaches a pose along a one-dimensional family of joint configurations (its self-motion),
and a motion that is easy with the elbow up may run into a joint limit with the elbow down.
This module spreads the verdict over the self-motion and makes the placement explicit:

* :func:`start_configurations`: up to ``k`` inverse-kinematics solutions of one pose, spread by
  joint-space arc length along the self-motion, each within the joint limits;
* :func:`feasibility`: the execution tracked by CLIK (:func:`dmpkit.clik.track`, docs/math.md
  §9) from each of them, and from how many it is feasible (:class:`FeasibilityReport`);
* :func:`place_base`: the robot's base on the table, chosen from the task's start and goal poses
  only (never from an execution, so the placement cannot favour one formulation).

Quaternions are unit, scalar first: ``w, x, y, z``. Lengths are in m, angles in rad, joint
speeds in rad/s.
"""

from __future__ import annotations

import math
import numbers
import statistics
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .. import _validate as v
from .._errors import DMPError
from ..quaternion import quat_to_rotation
from ..robots import KukaLWR4, check_robot
from ._common import fk_jacobian, pose_error
from .ik import initial_configuration
from .loop import track

__all__ = [
    "BASE_CLEARANCE",
    "BASE_GRID_HALF_WIDTH",
    "BASE_GRID_STEP",
    "EXPLORE_SEEDS",
    "FeasibilityReport",
    "IK_ITERATIONS",
    "LIMIT_MARGIN",
    "MIN_START_SPACING",
    "START_TOL",
    "StartSummary",
    "WALK_MAX_STEPS",
    "WALK_MIN_SINGULAR",
    "WALK_STEP",
    "arm_angle",
    "feasibility",
    "place_base",
    "start_configurations",
]

# -- constants ---------------------------------------------------------------------------------

#: Largest position error (m) and orientation error (rad) of a returned start configuration: the
#: default convergence tolerance of :func:`dmpkit.clik.initial_configuration`. Far below CLIK's
#: tracking tolerances (1 cm, 0.05 rad), so a start never contributes to a tracking error.
START_TOL = 1e-9
#: Distance (rad) every start configuration keeps from each joint limit, the default ``margin``
#: of :func:`dmpkit.clik.initial_configuration`: a start on a limit would make the first CLIK
#: step that moves the joint outward a joint-limit violation, a verdict about the start and not
#: about the DMP.
LIMIT_MARGIN = 0.05
#: Step of the walk along the self-motion (rad, Euclidean norm in joint space). Small enough that
#: a few Newton iterations bring the stepped configuration back onto the pose (the deviation
#: after a step is second order in the step), large enough that the joint-limited self-motion of
#: the LWR 4+ (6.6 rad of joint-space arc at its home pose) takes a few hundred steps at most.
WALK_STEP = 0.05
#: The walk stops where the smallest singular value of the Jacobian falls below this (m or rad
#: per rad): at a singular configuration the self-motion is no longer a single curve (the null
#: space of J has two dimensions), and which branch to follow is not defined.
WALK_MIN_SINGULAR = 1e-3
#: Largest number of steps of one walk in one direction (100 rad of arc at WALK_STEP, far more
#: than a self-motion of the LWR 4+ within its joint limits): a bound, not a tuning knob.
WALK_MAX_STEPS = 2000
#: Smallest joint-space arc length (rad) between two returned start configurations: a self-motion
#: segment shorter than ``k`` times this gives fewer than ``k`` starts rather than near-copies.
MIN_START_SPACING = 0.05
#: Random inverse-kinematics seeds, beyond the robot's home posture, tried by
#: :func:`start_configurations`: when the home seed does not converge, and, with
#: ``all_components=True``, to find the self-motion's other components (for the LWR 4+ at its
#: home pose, 5 to 8 components from 16 seeds and 15 from 200: arcs, cut by the joint limits,
#: of self-motions differing in the signs of the shoulder, elbow and wrist bends).
EXPLORE_SEEDS = 16
#: Levenberg-Marquardt iterations per IK attempt of :func:`start_configurations`: the default
#: 200 of :func:`dmpkit.clik.initial_configuration` stops some converging attempts at 1e-5 m,
#: short of :data:`START_TOL`.
IK_ITERATIONS = 500

#: Default grid of :func:`place_base`: base positions every ``BASE_GRID_STEP`` m (5 cm, the
#: precision of a robot's placement on a table by hand) within ``BASE_GRID_HALF_WIDTH`` m of the
#: task's centre along x and y. 1.05 m exceeds the LWR 4+'s horizontal reach from its axis
#: (0.79 m shoulder to wrist, plus the 0.078 m flange and a tool of up to 0.15 m), so every base
#: from which both poses can be reached is on the grid.
BASE_GRID_STEP = 0.05
BASE_GRID_HALF_WIDTH = 1.05
#: Keep-out radius (m) of :func:`place_base`: the task's start and goal positions stay at least
#: this far, horizontally, from the base axis, outside the robot's base and first link (about 0.1
#: m in radius; not a KUKA figure) with 5 cm to spare.
BASE_CLEARANCE = 0.15


# -- the self-motion ---------------------------------------------------------------------------


def _pose_error(p: Any, quat: Any, pd: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """:func:`pose_error` of the normalised quaternions (as :func:`orientation_error`)."""
    unit = [np.asarray(a, dtype=np.float64) for a in (quat, qd)]
    return pose_error(p, unit[0] / np.linalg.norm(unit[0]), pd, unit[1] / np.linalg.norm(unit[1]))


def _correct(
    fkj: Callable[[np.ndarray], tuple[Any, Any, Any]],
    q: np.ndarray,
    pd: np.ndarray,
    qd: np.ndarray,
    iterations: int = 20,
) -> np.ndarray | None:
    """Newton's method with minimal-norm steps back onto the pose (``None`` if it fails)."""
    for _ in range(iterations):
        p, quat, jac = fkj(q)
        e = _pose_error(p, quat, pd, qd)
        if max(float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))) <= START_TOL:
            return q
        # minimal-norm correction: it moves across the self-motion, not along it
        q = q + np.linalg.lstsq(jac, e, rcond=None)[0]
    return None


def _walk(
    fkj: Callable[[np.ndarray], tuple[Any, Any, Any]],
    q0: np.ndarray,
    pd: np.ndarray,
    qd: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    sign: float,
) -> tuple[list[np.ndarray], bool]:
    """Follow the self-motion from ``q0`` in one direction; the configurations passed (``q0``
    excluded) and whether the walk came back to ``q0`` (a closed loop)."""
    path: list[np.ndarray] = []
    q = q0
    previous: np.ndarray | None = None
    for step in range(WALK_MAX_STEPS):
        _, _, jac = fkj(q)
        _, s, vt = np.linalg.svd(jac)
        if s[-1] < WALK_MIN_SINGULAR:
            break
        direction = vt[-1]  # spans the null space of J: the self-motion's tangent
        if previous is None:
            # a deterministic orientation of the first step: its largest entry has sign `sign`
            largest = direction[int(np.argmax(np.abs(direction)))]
            direction = direction * (sign * math.copysign(1.0, largest))
        elif direction @ previous < 0.0:
            direction = -direction
        q_new = _correct(fkj, q + WALK_STEP * direction, pd, qd)
        if q_new is None or np.any(q_new <= lo) or np.any(q_new >= hi):
            break
        path.append(q_new)
        previous, q = direction, q_new
        if step >= 10 and float(np.linalg.norm(q_new - q0)) < WALK_STEP:
            return path, True
    return path, False


def _component(
    fkj: Callable[[np.ndarray], tuple[Any, Any, Any]],
    q0: np.ndarray,
    pd: np.ndarray,
    qd: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> tuple[np.ndarray, float]:
    """The self-motion through ``q0`` as an ordered polyline (m, n) and its arc length."""
    forward, closed = _walk(fkj, q0, pd, qd, lo, hi, 1.0)
    if closed:
        path = np.array([q0, *forward])
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        return path, float(seg.sum() + np.linalg.norm(path[-1] - path[0]))
    backward, _ = _walk(fkj, q0, pd, qd, lo, hi, -1.0)
    path = np.array([*backward[::-1], q0, *forward])
    return path, float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def _check_seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise DMPError(f"seed must be an integer >= 0, got {v.show(seed)}")
    return int(seed)


def start_configurations(
    robot: Any,
    pos: Any,
    quat: Any,
    k: int = 10,
    *,
    seed: int = 0,
    all_components: bool = False,
    explore: int = EXPLORE_SEEDS,
) -> np.ndarray:
    """Up to ``k`` joint configurations reaching one pose, spread along the arm's self-motion.

    A 7-joint arm reaches a 6-D pose along a one-dimensional family of configurations (its
    self-motion; for the LWR 4+ the elbow circling the shoulder-wrist line, :func:`arm_angle`),
    cut by the joint limits into arcs. There are several such arcs (components), which differ in
    the sign of a shoulder, elbow or wrist bend. By default only the one through the
    inverse-kinematics solution reached from the robot's ``home`` posture is used, so that the
    starts differ in arm angle only, as the postures an operator would choose between; with
    ``all_components`` the starts are spread over every component the seeds find. The method:

    1. Inverse kinematics (:func:`dmpkit.clik.initial_configuration`, one attempt of
       :data:`IK_ITERATIONS` each) from ``robot.home``, then from ``explore`` random seeds
       (uniform within the joint limits, reproducible with ``seed``) until one converges, or
       from all of them with ``all_components``. A solution within ``2 WALK_STEP`` of a
       component already traced lies on it and is dropped.
    2. Each solution is continued along the self-motion in both directions: a step of
       :data:`WALK_STEP` along the null space of the Jacobian (its right singular vector of
       singular value 0, which spans the range of ``N = I − J⁺J``; signed to continue the
       previous step), then Newton's method with minimal-norm steps ``J⁺ e`` back onto the pose
       (to :data:`START_TOL`). A walk stops before a configuration within :data:`LIMIT_MARGIN`
       of a joint limit, at a singular configuration (:data:`WALK_MIN_SINGULAR`), or where it
       closes a loop.
    3. The configurations returned are the walked ones nearest to evenly spaced joint-space arc
       lengths ``(j + ½) L / m``, ``j < m``, over the components traced (``L`` their total
       length, each counted :data:`MIN_START_SPACING` longer so that an isolated solution can be
       taken); ``m = k``, or fewer when ``L`` is shorter than ``k`` spacings.

    The spread is measured by joint-space arc length rather than by arm angle: it is defined for
    any arm, it tells apart configurations with the same elbow position (a flipped shoulder),
    and it is what differs for the joints that track the motion. Seeding IK at random and
    clustering the solutions would need many more solutions to cover an arc evenly. The arm
    angle of each start is reported by :func:`feasibility`.

    Parameters
    ----------
    robot : robot
        Any object following the robot protocol of :mod:`dmpkit.robots` with 7 or more joints
        (a one-dimensional self-motion or more), e.g. ``KukaLWR4(tool=...)``.
    pos : array_like, shape (3,)
        Position of the end effector (m, world frame).
    quat : array_like, shape (4,)
        Its orientation, ``w, x, y, z`` (normalised here).
    k : int, default 10
        Number of configurations wanted, >= 1.
    seed : int, default 0
        Seed of the random IK seeds (an integer >= 0): the result is a function of ``seed``.
    all_components : bool, default False
        Spread over every component the seeds find, not only the first.
    explore : int, default EXPLORE_SEEDS
        Random IK seeds after ``robot.home``.

    Returns
    -------
    ndarray, shape (m, n)
        ``m <= k`` configurations (rad) in order of arc length along the components (the first
        component found first), each reaching the pose within :data:`START_TOL` (m and rad) and
        at least :data:`LIMIT_MARGIN` inside every joint limit. ``m = 0`` (shape ``(0, n)``)
        when no seed reaches the pose within the limits: the pose is out of reach.

    Raises
    ------
    DMPError
        A robot not following the protocol or with fewer than 7 joints, a malformed pose, ``k``
        or ``explore`` out of range, a negative ``seed``.
    """
    n, limits, _ = check_robot(robot)
    if n < 7:
        raise DMPError(
            f"robot: {n} joints have no self-motion at a 6-D pose; start_configurations needs "
            "a redundant arm (7 or more joints); use dmpkit.clik.initial_configuration instead"
        )
    pd = v.as_vector(pos, "pos")
    qd = v.as_quat(quat, "quat")
    qd = qd / np.linalg.norm(qd)
    k_ = v.integer(k, "k", 1, 10_000)
    explore_ = v.integer(explore, "explore", 0, 10_000)
    if not isinstance(all_components, (bool, np.bool_)):
        raise DMPError(f"all_components must be True or False, got {v.show(all_components)}")
    rng = np.random.default_rng(_check_seed(seed))
    lo = limits[:, 0] + LIMIT_MARGIN
    hi = limits[:, 1] - LIMIT_MARGIN
    if np.any(lo >= hi):
        raise DMPError("robot.joint_limits: a joint range is narrower than 2 * LIMIT_MARGIN")
    lo_f = np.where(np.isfinite(lo), lo, -math.pi)
    hi_f = np.where(np.isfinite(hi), hi, math.pi)
    home = getattr(robot, "home", None)
    seeds = [None if home is None else v.as_vector(home, "robot.home", n)]
    seeds += [rng.uniform(lo_f, hi_f) for _ in range(explore_)]
    fkj = fk_jacobian(robot)
    components: list[tuple[np.ndarray, float]] = []
    for q_seed in seeds:
        try:
            q_ik = initial_configuration(
                robot,
                pd,
                qd,
                q_seed,
                tol=START_TOL,
                max_iter=IK_ITERATIONS,
                restarts=0,
                margin=LIMIT_MARGIN,
            )
        except DMPError:
            continue  # this seed does not converge; the others may
        if not (np.all(q_ik > lo - 1e-12) and np.all(q_ik < hi + 1e-12)):
            continue
        if any(np.min(np.linalg.norm(c - q_ik, axis=1)) < 2 * WALK_STEP for c, _ in components):
            continue
        components.append(_component(fkj, q_ik, pd, qd, lo - 1e-12, hi + 1e-12))
        if not all_components:
            break
    if not components:
        return np.empty((0, n))
    spans = [length + MIN_START_SPACING for _, length in components]
    total = float(sum(spans))
    m = max(1, min(k_, math.floor(total / MIN_START_SPACING + 1e-9)))
    offsets = np.concatenate([[0.0], np.cumsum(spans)])
    picks: list[np.ndarray] = []
    taken: set[tuple[int, int]] = set()
    for j in range(m):
        target = (j + 0.5) * total / m
        i = min(int(np.searchsorted(offsets, target, side="right")) - 1, len(components) - 1)
        path, length = components[i]
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        local = min(max(target - offsets[i] - 0.5 * MIN_START_SPACING, 0.0), length)
        idx = int(np.argmin(np.abs(arc - local)))
        if (i, idx) not in taken:
            taken.add((i, idx))
            picks.append(path[idx])
    return np.array(picks)


def arm_angle(robot: Any, q: Any) -> float:
    """The arm angle of an arm with a spherical shoulder and wrist (the LWR 4+): the angle of
    the elbow about the shoulder-wrist line.

    ``ψ = atan2(w · (r × e⊥), r · e⊥)`` with ``w`` the unit vector from the shoulder ``S`` to
    the wrist centre ``W``, ``e⊥`` the component of ``E − S`` (``E`` the elbow) orthogonal to
    ``w``, and ``r`` the reference: the base's z-axis (the upward direction) made orthogonal to
    ``w`` (the base's x-axis when ``w`` is vertical). ``ψ = 0``: the elbow in the vertical plane
    through the shoulder and the wrist, above the line; it grows turning about ``w``. Shimizu
    et al. (IEEE T-RO 24(5), 2008) take the elbow of the configuration with ``q3 = 0`` as the
    reference instead; a fixed direction makes ``ψ`` a function of the elbow's position alone.
    The self-motion of one end-effector pose changes ``ψ`` and nothing else of the arm's shape.

    Parameters
    ----------
    robot : DHRobot
        A 7-joint arm with ``joint_positions(q)`` whose rows 1, 3 and 5 are the shoulder, elbow
        and wrist centre (true of :class:`~dmpkit.robots.KukaLWR4`).
    q : array_like, shape (7,)
        Joint angles (rad).

    Returns
    -------
    float
        ``ψ`` in ``(−π, π]`` (rad); ``nan`` with the arm stretched (the elbow on the line).

    Raises
    ------
    DMPError
        The robot has no ``joint_positions`` or not 7 joints.
    """
    if not callable(getattr(robot, "joint_positions", None)) or robot.n_joints != 7:
        raise DMPError(
            "arm_angle: the robot needs 7 joints and joint_positions(q) (a DHRobot such as "
            "KukaLWR4) to locate its shoulder, elbow and wrist"
        )
    jp = robot.joint_positions(q)
    s, e, w = jp[1], jp[3], jp[5]
    base = getattr(robot, "base", None)
    frame = np.eye(4) if base is None else np.asarray(base)
    axis = w - s
    axis = axis / np.linalg.norm(axis)
    e_perp = (e - s) - ((e - s) @ axis) * axis
    if np.linalg.norm(e_perp) < 1e-9:
        return math.nan
    ref = frame[:3, 2] - (frame[:3, 2] @ axis) * axis
    if np.linalg.norm(ref) < 1e-6:
        ref = frame[:3, 0] - (frame[:3, 0] @ axis) * axis
    return float(math.atan2(float(axis @ np.cross(ref, e_perp)), float(ref @ e_perp)))


# -- feasibility over the starts ---------------------------------------------------------------


@dataclass(frozen=True)
class StartSummary:
    """The execution tracked from one start configuration (a digest of a
    :class:`~dmpkit.clik.TrackingResult`).

    Parameters
    ----------
    q0 : tuple of float
        The start configuration (rad).
    arm_angle : float or None
        Its :func:`arm_angle` (rad); ``None`` for a robot without one.
    feasible : bool
        :attr:`TrackingResult.feasible <dmpkit.clik.TrackingResult.feasible>`: no violation and
        tracked within the tolerances.
    peak_speed_ratio : float
        ``max_{k,i} |q̇_k,i| / q̇_max,i`` (above 1: a joint asked beyond its speed limit).
    joint_limit_violations, velocity_limit_violations, workbench_violations : int
        Number of runs of samples beyond a joint range, a speed limit, below the workbench.
    max_pos_error : float
        Largest position tracking error (m).
    max_ori_error : float
        Largest orientation tracking error (rad).
    first_violation_time : float or None
        Onset of the first violation (s), ``None`` without one.
    first_speed_violation_time : float or None
        Onset of the first joint-speed violation (s), ``None`` without one.
    """

    q0: tuple[float, ...]
    arm_angle: float | None
    feasible: bool
    peak_speed_ratio: float
    joint_limit_violations: int
    velocity_limit_violations: int
    workbench_violations: int
    max_pos_error: float
    max_ori_error: float
    first_violation_time: float | None
    first_speed_violation_time: float | None = None


@dataclass(frozen=True)
class FeasibilityReport:
    """An execution tracked from several start configurations of its first pose.

    Parameters
    ----------
    k_requested : int
        Start configurations asked for.
    starts : int
        Start configurations found (0: the first pose is out of reach).
    feasible : int
        Starts from which the execution is feasible (:attr:`StartSummary.feasible`).
    per_start : tuple of StartSummary
        One digest per start, in the order of :func:`start_configurations`.
    best_peak_speed_ratio, median_peak_speed_ratio : float or None
        Smallest and median over the starts of the peak joint-speed ratio; ``None`` without a
        start.
    clip_speed : bool
        Whether the joint speeds were saturated (:func:`dmpkit.clik.track`'s ``clip_speed``).
    """

    k_requested: int
    starts: int
    feasible: int
    per_start: tuple[StartSummary, ...]
    best_peak_speed_ratio: float | None
    median_peak_speed_ratio: float | None
    clip_speed: bool = False

    def speed_violation_starts(self, until: float) -> int:
        """Starts whose first joint-speed violation begins at or before ``until``.

        Parameters
        ----------
        until : float
            Time (s) from the start of the execution.

        Returns
        -------
        int
            How many of the :attr:`per_start` runs exceed a speed limit by then.
        """
        return sum(
            p.first_speed_violation_time is not None and p.first_speed_violation_time <= until
            for p in self.per_start
        )

    @property
    def label(self) -> str:
        """``"unreachable start"``, or ``"feasible from f/m"`` (``m`` starts found).

        Returns
        -------
        str
            The verdict in a few words, for tables and figures.
        """
        if self.starts == 0:
            return "unreachable start"
        return f"feasible from {self.feasible}/{self.starts}"

    def summary(self) -> dict[str, Any]:
        """A JSON-ready digest (plain Python types).

        Returns
        -------
        dict of str to object
            ``label``, ``k_requested``, ``starts``, ``feasible``, ``best_peak_speed_ratio``,
            ``median_peak_speed_ratio``, ``clip_speed`` and ``per_start`` (a list of dicts with
            the fields of :class:`StartSummary`, ``q0`` as a list).
        """
        return {
            "label": self.label,
            "k_requested": self.k_requested,
            "starts": self.starts,
            "feasible": self.feasible,
            "best_peak_speed_ratio": self.best_peak_speed_ratio,
            "median_peak_speed_ratio": self.median_peak_speed_ratio,
            "clip_speed": self.clip_speed,
            "per_start": [{**vars(s), "q0": list(s.q0)} for s in self.per_start],
        }


def _bench(workbench: Any) -> Any:
    """``(point, normal)`` from a :class:`dmpkit.scenarios.Plane` or a pair."""
    if workbench is not None and hasattr(workbench, "point") and hasattr(workbench, "normal"):
        return (workbench.point, workbench.normal)
    return workbench


def feasibility(
    robot: Any,
    execution: Any,
    *,
    k: int = 10,
    workbench: Any = None,
    seed: int = 0,
    clip_speed: bool = False,
    configurations: Any = None,
) -> FeasibilityReport:
    """Track an execution on the robot from up to ``k`` start configurations of its first pose
    and count those from which it is feasible (paper, section VI).

    The starts are :func:`start_configurations` of the execution's first pose, spread along the
    arm's self-motion, so the verdict does not hang on one arbitrary elbow position. Each is
    tracked by :func:`dmpkit.clik.track` (default gains, nothing clipped unless ``clip_speed``).

    Parameters
    ----------
    robot : robot
        The robot in the world frame of the execution (its base where the task wants it, e.g.
        ``KukaLWR4(tool=pen, base=place_base(...))``).
    execution : CartesianTrajectory
        What to track (``pos`` (K+1, 3) m, ``quat`` (K+1, 4) ``w, x, y, z``, ``vel``,
        ``omega``), world frame; its first pose is where the starts are computed.
    k : int, default 10
        Start configurations wanted.
    workbench : (point, normal) or Plane, optional
        A plane the end effector must stay above (e.g. ``scenario.workbench``).
    seed : int, default 0
        Seed of :func:`start_configurations`.
    clip_speed : bool, default False
        Saturate the commanded joint speeds (the robot then lags instead of violating).
    configurations : array_like, shape (m, n), optional
        Start configurations to use instead of computing them (e.g. shared by the executions of
        several formulations, which all start at the scenario's start pose).

    Returns
    -------
    FeasibilityReport
        ``starts = 0`` and the label ``"unreachable start"`` when the first pose is out of
        reach.

    Raises
    ------
    DMPError
        An execution without orientation, a malformed robot or ``configurations``, or an error
        of :func:`dmpkit.clik.track`.
    """
    n, _, _ = check_robot(robot)
    if not hasattr(execution, "pos") or not hasattr(execution, "quat"):
        raise DMPError(
            "execution: expected a CartesianTrajectory (pos and quat); for a position-only "
            "motion build one with the fixed orientation (see dmpkit.scenarios)"
        )
    pos = v.as_array(execution.pos, "execution.pos")
    quat = v.as_array(execution.quat, "execution.quat")
    if pos.ndim != 2 or quat.ndim != 2 or pos.shape[0] < 1:
        raise DMPError("execution: expected pos (K+1, 3) and quat (K+1, 4)")
    k_ = v.integer(k, "k", 1, 10_000)
    if configurations is None:
        q0s = start_configurations(robot, pos[0], quat[0], k_, seed=seed)
    else:
        q0s = v.as_array(configurations, "configurations")
        if q0s.ndim != 2 or q0s.shape[1] != n:
            raise DMPError(
                f"configurations: expected shape (m, {n}) (one start per row), got {q0s.shape}"
            )
    bench = _bench(workbench)
    has_angle = callable(getattr(robot, "joint_positions", None)) and n == 7
    rows: list[StartSummary] = []
    for q0 in q0s:
        res = track(robot, q0, execution, workbench=bench, clip_speed=clip_speed)
        s = res.summary()
        counts = res.counts
        rows.append(
            StartSummary(
                q0=tuple(float(x) for x in q0),
                arm_angle=arm_angle(robot, q0) if has_angle else None,
                feasible=bool(res.feasible),
                peak_speed_ratio=s["peak_speed_ratio"],
                joint_limit_violations=counts["joint_limit"],
                velocity_limit_violations=counts["velocity_limit"],
                workbench_violations=counts["workbench"],
                max_pos_error=s["max_pos_error"],
                max_ori_error=s["max_ori_error"],
                first_violation_time=s["first_violation_time"],
                first_speed_violation_time=min(
                    (x.time for x in res.violations if x.kind == "velocity_limit"), default=None
                ),
            )
        )
    ratios = [r.peak_speed_ratio for r in rows]
    return FeasibilityReport(
        k_requested=k_ if configurations is None else len(rows),
        starts=len(rows),
        feasible=sum(r.feasible for r in rows),
        per_start=tuple(rows),
        best_peak_speed_ratio=min(ratios) if ratios else None,
        median_peak_speed_ratio=float(statistics.median(ratios)) if ratios else None,
        clip_speed=bool(clip_speed),
    )


# -- base placement ----------------------------------------------------------------------------


@dataclass(frozen=True)
class _Reach:
    """An arm's reach model: shoulder in the base frame, wrist centre in the end-effector frame,
    and the shoulder-wrist distances it can take."""

    shoulder: np.ndarray
    wrist_in_ee: np.ndarray
    r_min: float
    r_max: float


def _reach_model(robot: Any) -> _Reach:
    """Derive the reach model from the robot's own kinematics (a base at the origin), checking
    that its rows 1, 3, 5 of ``joint_positions`` are a fixed shoulder, an elbow, a wrist centre."""
    if not callable(getattr(robot, "joint_positions", None)) or robot.n_joints != 7:
        raise DMPError(
            "robot_factory: place_base needs a 7-joint arm with joint_positions(q) and a "
            "spherical shoulder and wrist (e.g. KukaLWR4)"
        )
    limits = np.asarray(robot.joint_limits, dtype=np.float64)

    def frame_points(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        jp = robot.joint_positions(q)
        p, quat = robot.fk(q)
        return jp[1], quat_to_rotation(quat).T @ (jp[5] - p), float(np.linalg.norm(jp[5] - jp[1]))

    # three generic configurations (fixed, half-way into the ranges): a spherical shoulder and
    # wrist keep S fixed in the base frame and W fixed in the end-effector frame
    rng = np.random.default_rng(0)
    points = [frame_points(rng.uniform(0.5 * limits[:, 0], 0.5 * limits[:, 1])) for _ in range(3)]
    s_ref, w_ref, _ = points[0]
    for s_i, w_i, _ in points[1:]:
        if np.max(np.abs(s_i - s_ref)) > 1e-9 or np.max(np.abs(w_i - w_ref)) > 1e-9:
            raise DMPError(
                "robot_factory: the arm's shoulder (joint_positions row 1) or wrist centre (row "
                "5) moves with the joints; place_base's reach model needs a spherical shoulder "
                "and wrist (the LWR 4+'s)"
            )
    if not limits[3, 0] < 0.0 < limits[3, 1]:
        raise DMPError("robot_factory: the elbow's (joint 4) range excludes the stretched arm")
    # the shoulder-wrist distance depends on the elbow (joint 4) alone: stretched at q4 = 0,
    # folded as far as it goes at the end of its range farthest from 0
    bend = limits[3, 0] if abs(limits[3, 0]) > abs(limits[3, 1]) else limits[3, 1]
    r_max = frame_points(np.zeros(7))[2]
    r_min = frame_points(np.eye(7)[3] * bend)[2]
    return _Reach(np.array(s_ref), np.array(w_ref), r_min, r_max)


def _pose(x: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(x, (tuple, list)) or len(x) != 2:
        raise DMPError(f"{name}: expected a pose (pos (3,), quat (4,)), got {v.show(x)}")
    p = v.as_vector(x[0], f"{name}[0] (pos)")
    q = v.as_quat(x[1], f"{name}[1] (quat)")
    return p, q / np.linalg.norm(q)


def place_base(
    start: Any,
    goal: Any,
    *,
    tool: Any = None,
    height: float = 0.0,
    candidates: Any = None,
    robot_factory: Callable[..., Any] = KukaLWR4,
) -> np.ndarray:
    """Where to mount the robot for a task: the base position on the table that gives the
    task's start and goal poses the largest reach margin.

    The rule looks at the task's two poses only (the scenario's new start and goal), never at
    an execution, so the placement is the same for every formulation and cannot favour one.

    * Candidates: the base frame upright (z up, axes parallel to the world's), its origin on the
      mounting plane ``z = height``, on a grid of :data:`BASE_GRID_STEP` within
      :data:`BASE_GRID_HALF_WIDTH` of the start and goal positions' midpoint (snapped to the
      grid), or ``candidates``. Those within :data:`BASE_CLEARANCE` (horizontally) of the start
      or goal position are excluded.
    * Reach margin of a pose: with ``W`` its wrist centre (the pose moved back by the tool and
      the flange, a point fixed in the end-effector frame of a spherical-wrist arm) and ``S`` the
      shoulder, ``min(‖W − S‖ − r_min, r_max − ‖W − S‖)``: how far the shoulder-wrist distance
      is from both ends of the range the elbow allows. ``r_max`` = upper arm + forearm (0.40 +
      0.39 = 0.79 m for the LWR 4+, the arm stretched), ``r_min`` the distance with the elbow
      bent to its limit (120 deg: 0.395 m). Both are derived from the robot's kinematics.
    * Score of a base: the smaller margin of the two poses. The candidates are ranked by score
      (ties, to 1e-9 m, in grid order: x, then y ascending), and the first whose start and goal
      both have an inverse-kinematics solution within the joint limits
      (:func:`dmpkit.clik.initial_configuration`, its default margin) is returned.

    Parameters
    ----------
    start, goal : (pos, quat)
        The task's start and goal poses: positions (3,) in m, orientations (4,) ``w, x, y, z``,
        world frame.
    tool : array_like, shape (4, 4) or (3,), optional
        The tool the robot holds (a (4, 4) transform in the flange frame); default the flange.
    height : float, default 0
        Height of the mounting plane (m): the table the poses are given above, ``z = 0`` in the
        paper's scenarios.
    candidates : array_like, shape (m, 2) or (m, 3), optional
        Base positions to choose from (x, y on the plane ``z = height``, or x, y, z), instead of
        the grid.
    robot_factory : callable, default KukaLWR4
        ``robot_factory(base=..., tool=...)`` builds the robot (a 7-joint arm with
        ``joint_positions`` and a spherical shoulder and wrist).

    Returns
    -------
    ndarray, shape (3,)
        The base position (m, world frame); ``robot_factory(base=it, tool=tool)`` reaches both
        poses.

    Raises
    ------
    DMPError
        Malformed poses or candidates, a robot without the reach model's structure, or no
        candidate from which both poses can be reached (move them closer together or give
        ``candidates``).
    """
    p0, q0 = _pose(start, "start")
    p1, q1 = _pose(goal, "goal")
    h = float(v.as_vector([height], "height", 1)[0])
    reach = _reach_model(robot_factory(base=None, tool=tool))
    if candidates is None:
        centre = np.round(0.5 * (p0[:2] + p1[:2]) / BASE_GRID_STEP) * BASE_GRID_STEP
        steps = round(BASE_GRID_HALF_WIDTH / BASE_GRID_STEP)
        offsets = np.arange(-steps, steps + 1) * BASE_GRID_STEP
        gx, gy = np.meshgrid(centre[0] + offsets, centre[1] + offsets, indexing="ij")
        cand = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, h)], axis=1)
    else:
        c = v.as_array(candidates, "candidates")
        if c.ndim != 2 or c.shape[1] not in (2, 3) or c.shape[0] < 1:
            raise DMPError(f"candidates: expected shape (m, 2) or (m, 3), got {c.shape}")
        cand = c if c.shape[1] == 3 else np.column_stack([c, np.full(c.shape[0], h)])
    wrists = np.array(
        [
            p0 + quat_to_rotation(q0) @ reach.wrist_in_ee,
            p1 + quat_to_rotation(q1) @ reach.wrist_in_ee,
        ]
    )
    shoulders = cand + reach.shoulder  # the base upright: the shoulder is straight above it
    r = np.linalg.norm(wrists[None, :, :] - shoulders[:, None, :], axis=2)  # (m, 2)
    score = np.min(np.minimum(r - reach.r_min, reach.r_max - r), axis=1)
    horizontal = np.linalg.norm(np.stack([p0[:2], p1[:2]])[None] - cand[:, None, :2], axis=2)
    score[np.any(horizontal < BASE_CLEARANCE, axis=1)] = -math.inf
    order = np.argsort(-np.round(score, 9), kind="stable")
    for i in order:
        if not score[i] > 0.0:
            break  # the remaining candidates put a wrist centre out of the elbow's range
        robot = robot_factory(base=cand[i], tool=tool)
        try:
            initial_configuration(robot, p0, q0)
            initial_configuration(robot, p1, q1)
        except DMPError:
            continue
        return np.array(cand[i], dtype=np.float64)
    raise DMPError(
        "place_base: no candidate base reaches both the start and the goal within the joint "
        f"limits (wrist centres {np.linalg.norm(wrists[1] - wrists[0]):.3g} m apart, the arm's "
        f"shoulder-wrist range is [{reach.r_min:.3g}, {reach.r_max:.3g}] m); bring the poses "
        "closer together or give candidates="
    )
