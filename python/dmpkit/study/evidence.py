"""The numbers behind the paper's claims that the reproduction's per-scenario metrics do not
already hold: the pouring task measured as a task (tilt while carried, spill), the "R"'s stroke
gap, early speed bursts, the sweeps of section III, frame independence, and the sensitivity of
the printed scaling numbers to the rounding of the printed poses.

Every setting that places something in the task (the cup, the bottle's mouth) is derived from
the scenario's poses alone, never from an execution, so that no formulation is favoured.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import metrics as m
from ..dmp import OrientationDMP, PositionDMP
from ..quaternion import quat_normalize, quat_to_rotation
from ..scenarios import DEMO_RATE_HZ, Demonstration, Scenario

__all__ = [
    "BOTTLE_MOUTH",
    "CUP_RADIUS",
    "DISPLACEMENT_FRACTIONS",
    "GAINS",
    "PRINT_ROUNDING",
    "PourGeometry",
    "bio_eq6_as_printed",
    "bio_eq6_on_robot",
    "displacement_sweep",
    "frame_independence",
    "gain_sweep",
    "pour_geometry",
    "pour_report",
    "printed_numbers_range",
    "reach_report",
    "shared_coordinate_execution",
]

#: The bottle's mouth along its axis (the tool y-axis of the pouring scenario) from the grasp
#: point (m): a 0.75 l bottle is about 0.30 m long and is held near its middle.
BOTTLE_MOUTH = 0.12
#: The glass's mouth radius (m): a drinking glass of 8 cm diameter.
CUP_RADIUS = 0.04
#: Relative displacements of the new start-to-goal vector from the demonstrated one for the
#: section III sweep: ``g - y0 = (g_d - y0_d) + f ‖g_d - y0_d‖ u`` with ``u`` a fixed unit
#: direction orthogonal to the demonstrated one.
DISPLACEMENT_FRACTIONS = (0.05, 0.1, 0.25, 0.5, 1.0, 2.0)
#: Half the last printed digit of the paper's poses (two decimals).
PRINT_ROUNDING = 0.005
#: Samples of the rounding box for :func:`printed_numbers_range` (fixed seed).
ROUNDING_SAMPLES = 400


@dataclass(frozen=True)
class PourGeometry:
    """Where the glass is, from the scenario's goal pose: the bottle pours there, so the glass
    stands under its mouth at the goal.

    Parameters
    ----------
    cup : ndarray, shape (3,)
        The glass's centre (m, world frame): the bottle mouth's position at the new goal pose.
    mouth_offset : ndarray, shape (3,)
        The mouth in the tool frame (m): :data:`BOTTLE_MOUTH` along ``axis``.
    axis : ndarray, shape (3,)
        The bottle's axis (bottom to mouth) in the tool frame: the unit vector of the
        scenario's ``tool_axis``.
    """

    cup: np.ndarray
    mouth_offset: np.ndarray
    axis: np.ndarray


def pour_geometry(s: Scenario) -> PourGeometry:
    """The pouring task's glass and bottle, from the scenario's tool axis and goal pose.

    Parameters
    ----------
    s : Scenario
        A scenario whose ``tool_axis`` is the bottle's axis.

    Returns
    -------
    PourGeometry
        The glass under the mouth at the goal pose, the mouth :data:`BOTTLE_MOUTH` along the
        bottle's axis.
    """
    axis = np.eye(3)[s.tool_axis]
    mouth = BOTTLE_MOUTH * axis
    cup = s.goal + quat_to_rotation(s.q_goal) @ mouth
    return PourGeometry(cup=cup, mouth_offset=mouth, axis=axis)


def pour_report(s: Scenario, execution: Any) -> dict[str, Any]:
    """Tilt while carried and spill at each critical angle of an execution of the pouring task.

    Parameters
    ----------
    s : Scenario
        The pouring scenario.
    execution : CartesianTrajectory
        An execution from the scenario's new start to its new goal.

    Returns
    -------
    dict
        ``start_tilt_deg`` (the bottle's tilt from vertical at the start), ``transport_tilt_deg``
        (its largest tilt while more than ``TRANSPORT_DISTANCE`` from the goal),
        ``tilt_gain_deg`` (the second less the first) and ``spill`` (angle in degrees ->
        ``spilled``, ``spill_samples``, ``first_spill_time``).
    """
    g = pour_geometry(s)
    tilt = m.tool_tilt(execution.quat, g.axis)
    carried = m.transport_tilt(execution.pos, execution.quat, s.goal, axis=g.axis)
    out: dict[str, Any] = {
        "start_tilt_deg": math.degrees(float(tilt[0])),
        "transport_tilt_deg": math.degrees(carried.max_tilt),
        "tilt_gain_deg": math.degrees(carried.max_tilt - float(tilt[0])),
        "spill": {},
    }
    reports = m.spill_at_angles(
        execution.pos, execution.quat, g.cup, CUP_RADIUS, g.mouth_offset, axis=g.axis
    )
    for angle, r in reports.items():
        first = None if r.first_spill_index is None else float(execution.t[r.first_spill_index])
        out["spill"][int(angle)] = {
            "spilled": bool(r.spilled),
            "spill_samples": int(r.spill_samples),
            "first_spill_time": first,
        }
    return out


def _kw(s: Scenario, formulation: str) -> dict[str, Any]:
    return dict(
        n_kernels=s.n_kernels,
        alpha_z=s.alpha_z,
        beta_z=s.beta_z,
        alpha_x=s.alpha_x,
        formulation=formulation,
    )


def _orthogonal(v: np.ndarray) -> np.ndarray:
    """A fixed unit vector orthogonal to ``v`` (the least-aligned axis, made orthogonal)."""
    e = np.eye(3)[int(np.argmin(np.abs(v)))]
    u = e - (e @ v) / (v @ v) * v
    return u / np.linalg.norm(u)


def displacement_sweep(s: Scenario, demo: Demonstration) -> dict[str, list[float | None]]:
    """Shape distortion of each formulation as the new start-to-goal vector moves away from
    the demonstrated one (section III: ``bio`` is good only for small displacements).

    Parameters
    ----------
    s : Scenario
        The scenario whose gains and kernel count every formulation's :class:`PositionDMP` is
        built with (its poses are not used: the start and goals come from ``demo``).
    demo : Demonstration
        The demonstration the formulations are trained on: its first position is the
        execution's start, its last the goal the new goals are moved from.

    Returns
    -------
    dict
        ``fractions`` (:data:`DISPLACEMENT_FRACTIONS`) and, per formulation, the shape
        distortion at each (``None`` where it cannot encode the demo).
    """
    y0, gd = demo.pos[0], demo.pos[-1]
    d = gd - y0
    u = _orthogonal(d)
    out: dict[str, list[float | None]] = {"fractions": list(DISPLACEMENT_FRACTIONS)}
    dt = 1.0 / DEMO_RATE_HZ
    for f in ("original", "bio", "global"):
        try:
            dmp = PositionDMP(**_kw(s, f)).fit(demo.t, demo.pos)
        except Exception:  # noqa: BLE001 - a refusal: no values for this formulation
            out[f] = [None] * len(DISPLACEMENT_FRACTIONS)
            continue
        goals = np.array([gd + frac * np.linalg.norm(d) * u for frac in DISPLACEMENT_FRACTIONS])
        batch = dmp.rollout_batch(y0, goals, dt)
        out[f] = [m.shape_distortion(demo.pos, p[: len(demo.t)]) for p in batch.pos]
    return out


def shared_coordinate_execution(s: Scenario, demo: Demonstration) -> dict[str, Any]:
    """Each formulation executed to a new goal that shares the start's ``z`` (section III:
    ``original`` cannot execute such a task: its ``z`` forcing is scaled by ``g_z - y0_z = 0``).

    Parameters
    ----------
    s : Scenario
        The scenario: its gains, its new start, the ``x`` and ``y`` of its new goal (its ``z``
        is replaced by the start's) and its ``R_g`` choice.
    demo : Demonstration
        The demonstration the formulations are trained on; its ``z`` range (m) is the extent
        the executions' are divided by.

    Returns
    -------
    dict
        ``goal`` (the shared-``z`` goal, m) and, per formulation: ``z_extent_ratio`` (the
        execution's ``z`` range over the demo's) and ``shape_distortion``.
    """
    goal = np.array([s.goal[0], s.goal[1], s.start[2]])
    dt = 1.0 / DEMO_RATE_HZ
    demo_extent = float(np.ptp(demo.pos[:, 2]))
    out: dict[str, Any] = {"goal": goal.tolist()}
    for f in ("original", "bio", "global"):
        dmp = PositionDMP(**_kw(s, f)).fit(demo.t, demo.pos)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ex = dmp.rollout(s.start, goal, dt, rotation=s.rotation)
        out[f] = {
            "z_extent_ratio": float(np.ptp(ex.pos[:, 2])) / demo_extent,
            "shape_distortion": m.shape_distortion(demo.pos, ex.pos[: len(demo.t)]),
        }
    return out


def frame_independence(s: Scenario, demo: Demonstration, seed: int = 0) -> dict[str, float]:
    """How far each formulation's execution moves when the demonstration, the start and the
    goal are all turned by one rotation (a frame change): 0 for a frame-independent one.

    Parameters
    ----------
    s : Scenario
        The scenario: its gains and its new start and goal positions (turned with the demo);
        the rollouts use the free ``R_g``, since a workbench or plane is tied to the frame.
    demo : Demonstration
        The demonstration the formulations are trained on, as given and turned.
    seed : int, default 0
        Seed of the random rotation.

    Returns
    -------
    dict
        Per formulation, the largest distance (m) between the turned execution and the
        execution of the turned task.
    """
    rng = np.random.default_rng(seed)
    r = quat_to_rotation(rng.normal(size=4))  # a random rotation (normalised there)
    dt = 1.0 / DEMO_RATE_HZ
    out = {}
    for f in ("original", "bio", "global"):
        # the free rotation: a workbench or plane is itself tied to the frame
        base = PositionDMP(**_kw(s, f)).fit(demo.t, demo.pos)
        turned = PositionDMP(**_kw(s, f)).fit(demo.t, demo.pos @ r.T)
        a_ex = base.rollout(s.start, s.goal, dt).pos @ r.T
        b_ex = turned.rollout(r @ s.start, r @ s.goal, dt).pos
        out[f] = float(np.max(np.linalg.norm(a_ex - b_ex, axis=1)))
    return out


def printed_numbers_range(
    s: Scenario, demo: Demonstration, long_way: bool
) -> dict[str, tuple[float, float, float]]:
    """``global``'s orientation ``s_g`` and ``R_g`` angle, computed from the printed poses,
    and their range over every rounding of the printed quaternions (each component within
    :data:`PRINT_ROUNDING`): a printed number inside the range is reproduced.

    Parameters
    ----------
    s : Scenario
        The scenario: its printed orientations (the demo's and the execution's start and goal
        quaternions, ``w, x, y, z``) and its ``R_g`` choice.
    demo : Demonstration
        Not read: the numbers follow from the printed poses alone (taken for a call like the
        other measurements').
    long_way : bool
        Take the execution's initial orientation error the long way.

    Returns
    -------
    dict
        ``s_g`` and ``angle`` (rad): (value, low, high).
    """
    rng = np.random.default_rng(0)
    quats = [s.demo_q_start, s.demo_q_goal, s.q_start, s.q_goal]
    values = []
    for k in range(ROUNDING_SAMPLES + 1):
        qs = [
            q if k == 0 else quat_normalize(q + rng.uniform(-PRINT_ROUNDING, PRINT_ROUNDING, 4))
            for q in quats
        ]
        e0d = m.initial_orientation_error(qs[0], qs[1])
        e0 = m.initial_orientation_error(qs[2], qs[3], long_way)
        s_g, r_g = m.global_scaling(e0d, e0, s.rotation)
        values.append((s_g, m.axis_angle(r_g)[1]))
    v = np.array(values)
    return {
        "s_g": (float(v[0, 0]), float(v[:, 0].min()), float(v[:, 0].max())),
        "angle": (float(v[0, 1]), float(v[:, 1].min()), float(v[:, 1].max())),
    }


def bio_eq6_as_printed(s: Scenario, demo: Demonstration) -> dict[str, Any]:
    """``bio``'s orientation with the start term of eq. 6 as printed (the opposite sign of
    the project's law, docs/math.md §4), executed by stepping a ``bio`` runner with the
    coupling ``-2 α_z β_z e_Q,0 x`` that turns one law into the other (held over each Euler
    step, as the law's own terms are). Not a public formulation: the reproduction's only.

    Parameters
    ----------
    s : Scenario
        The scenario whose new start and goal orientations are used.
    demo : Demonstration
        The demonstration ``bio`` is trained on.

    Returns
    -------
    dict
        For ``"law"`` (the project's) and ``"printed"``: ``peak_angular_speed`` (rad/s),
        ``peak_angular_speed_ratio`` (over the demo's peak), ``initial_angular_acceleration``
        (rad/s², at the first step), the early burst (``early_ratio``, ``early_time``) and
        ``trajectory``: the pose execution (``bio``'s position and this orientation), a
        :class:`~dmpkit.CartesianTrajectory`.
    """
    from ..trajectory import CartesianTrajectory

    dmp = OrientationDMP(**_kw(s, "bio")).fit(demo.t, demo.quat)
    dt = 1.0 / DEMO_RATE_HZ
    pos = PositionDMP(**_kw(s, "bio")).fit(demo.t, demo.pos).rollout(s.start, s.goal, dt)
    n = pos.t.shape[0] - 1
    omega_demo = float(np.max(np.linalg.norm(m.angular_velocity(demo.t, demo.quat), axis=1)))
    out: dict[str, Any] = {}
    for label, sign in (("law", 0.0), ("printed", 1.0)):
        run = dmp.start(s.q_start, s.q_goal)
        e0 = np.array(run.error)
        gain = -2.0 * s.alpha_z * s.beta_z * sign
        quat, omega = np.empty((n + 1, 4)), np.empty((n + 1, 3))
        omega_dot, error = np.zeros((n + 1, 3)), np.empty((n + 1, 3))
        quat[0], omega[0], error[0] = run.quat, run.omega, run.error
        for k in range(n):
            run.step(dt, coupling=gain * e0 * run.phase)
            quat[k + 1], omega[k + 1], error[k + 1] = run.quat, run.omega, run.error
            omega_dot[k + 1] = run.omega_dot
        burst = m.early_burst(pos.t, omega)
        peak = float(np.max(np.linalg.norm(omega, axis=1)))
        out[label] = {
            "peak_angular_speed": peak,
            "peak_angular_speed_ratio": peak / omega_demo,
            "initial_angular_acceleration": float(np.linalg.norm(omega_dot[1])),
            "early_ratio": burst.ratio,
            "early_time": burst.time,
            "trajectory": CartesianTrajectory(
                pos.t, pos.pos, pos.vel, pos.acc, quat, omega, omega_dot, pos.phase, error
            ),
        }
    return out


def bio_eq6_on_robot(s: Scenario, eq6: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Both signs of ``bio``'s orientation law (:func:`bio_eq6_as_printed`) tracked on the
    LWR 4+ from the robot check's start configurations (:func:`dmpkit.scenarios.robot_placement`).

    Parameters
    ----------
    s : Scenario
        The scenario (its robot placement and tool).
    eq6 : dict
        :func:`bio_eq6_as_printed`'s result for ``s``.

    Returns
    -------
    dict
        For ``"law"`` and ``"printed"``: ``label``, ``starts``, ``median_peak_speed_ratio`` and
        ``early_velocity_starts`` (starts whose first speed violation falls in the first
        ``EARLY_FRACTION`` of the motion).
    """
    from ..clik import feasibility
    from ..robots import KukaLWR4
    from ..scenarios import robot_placement

    base, _, starts = robot_placement(s)
    out: dict[str, dict[str, Any]] = {}
    for label in ("law", "printed"):
        traj = eq6[label]["trajectory"]
        if starts.shape[0] == 0:
            out[label] = {"label": "unreachable start", "starts": 0}
            continue
        robot = KukaLWR4(base=base, tool=s.tool)
        rep = feasibility(robot, traj, configurations=starts)
        out[label] = {
            "label": rep.label,
            "starts": rep.starts,
            "median_peak_speed_ratio": rep.median_peak_speed_ratio,
            "early_velocity_starts": rep.speed_violation_starts(
                m.EARLY_FRACTION * float(traj.t[-1])
            ),
        }
    return out


#: Gains ``alpha_z`` of the bio gain sweep (``beta_z = alpha_z / 4``, critically damped).
GAINS = (10.0, 20.0, 40.0, 80.0, 160.0, 320.0)


def gain_sweep(s: Scenario, demo: Demonstration) -> dict[str, list[float]]:
    """``bio`` executed to the scenario's new start and goal with each of :data:`GAINS`
    (section III: large gains give an early velocity peak, small ones poor tracking).

    Parameters
    ----------
    s : Scenario
        The scenario whose new start and goal are used.
    demo : Demonstration
        The demonstration ``bio`` is trained on, once per gain.

    Returns
    -------
    dict
        ``gains``; per gain the early burst's ``early_ratio`` and ``early_time`` (s) of the
        linear speed, and ``goal_error`` (m): the distance from the goal at the end of the
        nominal duration.
    """
    dt = 1.0 / DEMO_RATE_HZ
    out: dict[str, list[float]] = {"gains": list(GAINS), "early_ratio": [], "early_time": []}
    out["goal_error"] = []
    for a in GAINS:
        kw = {**_kw(s, "bio"), "alpha_z": a, "beta_z": a / 4.0}
        dmp = PositionDMP(**kw).fit(demo.t, demo.pos)
        ex = dmp.rollout(s.start, s.goal, dt)
        burst = m.early_burst(ex.t, ex.vel)
        out["early_ratio"].append(burst.ratio)
        out["early_time"].append(burst.time)
        out["goal_error"].append(float(np.linalg.norm(ex.pos[-1] - s.goal)))
    return out


def reach_report(s: Scenario, execution: Any) -> dict[str, Any]:
    """Samples of an execution outside the LWR 4+'s reach: farther from the shoulder (the
    second joint's axis, ``d_1`` above the base the robot check mounts it on) than the arm
    stretched (upper arm, forearm, flange and the scenario's tool). A coarse check of
    "exceeds the workspace" (section III); the robot check's joint limits are the fine one.

    Parameters
    ----------
    s : Scenario
        The scenario (its robot placement and tool).
    execution : CartesianTrajectory
        The execution (tool positions, m).

    Returns
    -------
    dict
        ``outside`` (samples), ``radius`` (m) and ``max_distance`` (m, from the shoulder).
    """
    from ..robots.kuka_lwr4 import LWR4_D
    from ..scenarios import robot_placement

    base, _, _ = robot_placement(s)
    shoulder = np.asarray(base) + np.array([0.0, 0.0, LWR4_D[0]])
    radius = float(sum(LWR4_D[1:]) + np.linalg.norm(s.tool))
    dist = np.linalg.norm(execution.pos - shoulder, axis=1)
    return {
        "outside": m.reach_violations(execution.pos, shoulder, 0.0, radius),
        "radius": radius,
        "max_distance": float(dist.max()),
    }
