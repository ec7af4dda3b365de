"""Start configurations spread along the LWR 4+'s self-motion (dmpkit.clik), feasibility
counted over them, the tools of the paper's tasks, and the base placement from the task's
poses."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import dmpkit
from dmpkit import clik
from dmpkit.clik import starts as sr
from dmpkit.quaternion import quat_mul, quat_to_rotation
from dmpkit.robots import DHRobot, KukaLWR4
from dmpkit.scenarios import SCENARIOS

#: What "reaches the pose" means for a start configuration (m, rad): the protocol promises
#: START_TOL = 1e-9; 1e-6 leaves room for round-off in the forward kinematics recomputed here
#: and is still four orders of magnitude below CLIK's tracking tolerances (1 cm, 0.05 rad).
POS_TOL = 1e-6
ORI_TOL = 1e-6
#: Two starts closer than this in joint space (rad, Euclidean) would be the same posture for
#: the tracking verdict. At the home pose the spread picks are ~0.65 rad apart (arc length 6.6
#: rad over 10 picks); 0.1 rad is well below that and far above the walk's 0.05 rad step noise.
MIN_PAIRWISE = 0.1
#: The picks must cover the self-motion, not one end of it: at the home pose the arc spans the
#: arm angles -1.67 to +1.67 rad; requiring 1 rad (57 deg) of arm angle is a loose lower bound.
MIN_ARM_ANGLE_SPAN = 1.0
#: Number of starts asked for in the tests (the protocol's default).
K = 10


@pytest.fixture(scope="module")
def robot() -> KukaLWR4:
    return KukaLWR4()


@pytest.fixture(scope="module")
def home_pose(robot):
    """A comfortable pose: the flange at the robot's home posture (elbow up, pointing down)."""
    return robot.fk(robot.home)


@pytest.fixture(scope="module")
def starts(robot, home_pose):
    return sr.start_configurations(robot, *home_pose, K, seed=0)


def pose_errors(robot, q, pos, quat):
    p, qa = robot.fk(q)
    return float(np.linalg.norm(p - pos)), float(np.linalg.norm(clik.orientation_error(quat, qa)))


def small_motion(robot, tau=None):
    """An easy execution near the home pose: 5 cm along y and 3 cm up with a 0.2 rad turn
    about the vertical in 1 s (fitted by a CartesianDMP, rolled out at 500 Hz); ``tau`` plays
    it faster."""
    p0, q0 = robot.fk(robot.home)
    t = np.linspace(0.0, 1.0, 101)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    y = p0 + s[:, None] * np.array([0.0, 0.05, 0.03])
    th = 0.2 * s
    turn = np.stack([np.cos(th / 2), 0 * th, 0 * th, np.sin(th / 2)], axis=1)
    q = np.array([quat_mul(a, q0) for a in turn])
    dmp = dmpkit.CartesianDMP(n_kernels=20).fit(t, y, q)
    return dmp.rollout(y[0], y[-1], q[0], q[-1], dt=0.002, tau=tau)


# -- start configurations ----------------------------------------------------------------------


def test_every_start_reaches_the_pose_within_the_limits(robot, home_pose, starts):
    assert starts.shape == (K, 7)
    lim = robot.joint_limits
    for q in starts:
        e_p, e_o = pose_errors(robot, q, *home_pose)
        assert e_p <= POS_TOL and e_o <= ORI_TOL
        assert np.all(q > lim[:, 0]) and np.all(q < lim[:, 1])
        # the promised margin (to round-off): a start on a limit would be a violation at once
        assert np.all(q - lim[:, 0] >= sr.LIMIT_MARGIN - 1e-9)
        assert np.all(lim[:, 1] - q >= sr.LIMIT_MARGIN - 1e-9)


def test_starts_are_distinct_and_spread_along_the_self_motion(robot, starts):
    d = np.linalg.norm(starts[:, None, :] - starts[None, :, :], axis=2)
    assert d[np.triu_indices(len(starts), 1)].min() > MIN_PAIRWISE
    psi = np.array([sr.arm_angle(robot, q) for q in starts])
    assert np.all(np.isfinite(psi))
    assert np.ptp(psi) > MIN_ARM_ANGLE_SPAN
    # ordered by arc length along one component: the arm angle moves one way
    assert np.all(np.diff(psi) > 0) or np.all(np.diff(psi) < 0)


def test_every_component_also_reaches_the_pose(robot, home_pose):
    qs = sr.start_configurations(robot, *home_pose, K, all_components=True)
    assert qs.shape == (K, 7)
    for q in qs:
        e_p, e_o = pose_errors(robot, q, *home_pose)
        assert e_p <= POS_TOL and e_o <= ORI_TOL
    d = np.linalg.norm(qs[:, None, :] - qs[None, :, :], axis=2)
    assert d[np.triu_indices(len(qs), 1)].min() > MIN_PAIRWISE


@pytest.mark.slow
def test_start_configurations_are_deterministic_per_seed(robot, home_pose, starts):
    assert np.array_equal(sr.start_configurations(robot, *home_pose, K, seed=0), starts)
    a = sr.start_configurations(robot, *home_pose, 4, seed=3, all_components=True)
    b = sr.start_configurations(robot, *home_pose, 4, seed=3, all_components=True)
    assert np.array_equal(a, b)


def test_a_short_request_gives_that_many(robot, home_pose):
    qs = sr.start_configurations(robot, *home_pose, 1)
    assert qs.shape == (1, 7)


@pytest.mark.slow
def test_an_unreachable_pose_gives_no_start(robot):
    far = np.array([2.0, 0.0, 0.3])  # 2 m from the base: beyond the 1.18 m the arm reaches
    quat = np.array([0.0, 1.0, 0.0, 0.0])
    qs = sr.start_configurations(robot, far, quat, K, explore=2)
    assert qs.shape == (0, 7)
    t = np.linspace(0.0, 0.1, 51)
    traj = dmpkit.CartesianTrajectory(
        t,
        np.tile(far, (51, 1)),
        np.zeros((51, 3)),
        np.zeros((51, 3)),
        np.tile(quat, (51, 1)),
        np.zeros((51, 3)),
        np.zeros((51, 3)),
        np.ones(51),
        np.zeros((51, 3)),
    )
    rep = sr.feasibility(robot, traj)  # computes the (no) starts itself
    assert (rep.starts, rep.feasible, rep.label) == (0, 0, "unreachable start")
    assert rep.best_peak_speed_ratio is None and rep.median_peak_speed_ratio is None


# -- feasibility over the starts ---------------------------------------------------------------


def test_a_slow_easy_motion_is_feasible_from_every_start(robot):
    rep = sr.feasibility(robot, small_motion(robot), k=K)
    assert rep.starts == K and rep.feasible == K
    assert rep.label == f"feasible from {K}/{K}"
    assert rep.best_peak_speed_ratio <= rep.median_peak_speed_ratio < 1.0
    for row in rep.per_start:
        assert row.feasible and row.velocity_limit_violations == 0
        assert row.joint_limit_violations == 0 and row.first_violation_time is None
        assert row.arm_angle is not None and math.isfinite(row.arm_angle)
    json.dumps(rep.summary())  # JSON-ready, for metrics.json


def test_a_ten_times_too_fast_motion_violates_the_speed_limits(robot, starts):
    rep = sr.feasibility(robot, small_motion(robot, tau=0.1), configurations=starts)
    assert rep.starts == K and rep.feasible == 0
    assert rep.label == f"feasible from 0/{K}"
    assert all(row.velocity_limit_violations > 0 for row in rep.per_start)
    assert rep.best_peak_speed_ratio > 1.0


def test_the_starts_are_those_of_the_executions_first_pose(robot):
    ex = small_motion(robot)
    rep = sr.feasibility(robot, ex, k=4, seed=1)
    expected = sr.start_configurations(robot, ex.pos[0], ex.quat[0], 4, seed=1)
    assert np.array_equal(np.array([row.q0 for row in rep.per_start]), expected)


def test_the_report_is_frozen(robot, starts):
    rep = sr.feasibility(robot, small_motion(robot, tau=0.1), configurations=starts[:2])
    with pytest.raises(AttributeError):
        rep.feasible = 2  # type: ignore[misc]


# -- tools ---------------------------------------------------------------------------------------


def test_the_scenario_tools_follow_the_scenarios_axes():
    pen, bottle = np.array(SCENARIOS["planar_r"].tool), np.array(SCENARIOS["pouring"].tool)
    assert 0.10 <= pen[2] <= 0.15 and np.allclose(pen[:2], 0.0)
    assert np.allclose(bottle, [0.0, 0.0, 0.10])
    assert np.allclose(SCENARIOS["free"].tool, 0.0)  # the flange itself
    # the pen's axis (tool z) is the one the "R" scenario keeps normal to the wall
    r_pen = SCENARIOS["planar_r"]
    assert r_pen.tool_axis == 2
    axis = quat_to_rotation(r_pen.q_start) @ [0.0, 0.0, 1.0]
    assert abs(axis @ r_pen.task_plane.normal) > 1 - 1e-9
    # the bottle's axis (tool y) is upright at the pouring start
    pour = SCENARIOS["pouring"]
    assert pour.tool_axis == 1
    assert (quat_to_rotation(pour.q_start) @ [0.0, 1.0, 0.0])[2] > 0.99


def test_a_tool_puts_the_end_effector_at_the_tool_centre_point():
    base = np.array([0.3, -0.2, 0.0])
    tool = SCENARIOS["planar_r"].tool
    r = KukaLWR4(tool=tool, base=base)
    flange = KukaLWR4(base=base)
    q = np.array(r.home)
    t = np.eye(4)
    t[:3, 3] = tool
    np.testing.assert_allclose(r.fk_matrix(q), flange.fk_matrix(q) @ t, atol=1e-12)


# -- base placement ------------------------------------------------------------------------------


def test_place_base_makes_the_free_space_task_reachable():
    s = SCENARIOS["free"]
    # today, with the robot at the origin, the free-space start is out of reach
    assert sr.start_configurations(KukaLWR4(), s.start, s.q_start, 1, explore=4).shape[0] == 0
    base = sr.place_base((s.start, s.q_start), (s.goal, s.q_goal))
    assert base.shape == (3,) and base[2] == 0.0  # on the table
    for p in (s.start, s.goal):  # outside the robot's base column
        assert np.linalg.norm(p[:2] - base[:2]) >= sr.BASE_CLEARANCE
    robot = KukaLWR4(base=base)
    for pos, quat in ((s.start, s.q_start), (s.goal, s.q_goal)):
        qs = sr.start_configurations(robot, pos, quat, 3)
        assert qs.shape[0] >= 1
        e_p, e_o = pose_errors(robot, qs[0], pos, quat)
        assert e_p <= POS_TOL and e_o <= ORI_TOL


def test_place_base_is_deterministic_and_takes_given_candidates():
    s = SCENARIOS["free"]
    start, goal = (s.start, s.q_start), (s.goal, s.q_goal)
    a = sr.place_base(start, goal)
    assert np.array_equal(a, sr.place_base(start, goal))
    # the origin (the paper's placement) is refused: it cannot reach the start
    only = sr.place_base(start, goal, candidates=[[0.0, 0.0], a[:2]])
    assert np.array_equal(only, a)
    with pytest.raises(dmpkit.DMPError, match="no candidate base"):
        sr.place_base(start, goal, candidates=[[0.0, 0.0]])


def test_place_base_keeps_the_pouring_task_reachable_with_the_bottle():
    s = SCENARIOS["pouring"]
    base = sr.place_base((s.start, s.q_start), (s.goal, s.q_goal), tool=s.tool)
    robot = KukaLWR4(tool=s.tool, base=base)
    for pos, quat in ((s.start, s.q_start), (s.goal, s.q_goal)):
        clik.initial_configuration(robot, pos, quat)  # raises if out of reach


# -- errors --------------------------------------------------------------------------------------


def test_bad_arguments_are_refused_with_a_fix(robot, home_pose):
    with pytest.raises(dmpkit.DMPError, match="k must be an integer"):
        sr.start_configurations(robot, *home_pose, 0)
    with pytest.raises(dmpkit.DMPError, match="seed must be an integer >= 0"):
        sr.start_configurations(robot, *home_pose, 2, seed=-1)
    six = DHRobot([0.3] * 6, [0.0] * 6, [0.0] * 6, [[-3.0, 3.0]] * 6, [1.0] * 6)
    with pytest.raises(dmpkit.DMPError, match="redundant arm"):
        sr.start_configurations(six, *home_pose, 2)
    with pytest.raises(dmpkit.DMPError, match="configurations: expected shape"):
        sr.feasibility(robot, small_motion(robot), configurations=np.zeros((2, 6)))
    with pytest.raises(dmpkit.DMPError, match="start: expected a pose"):
        sr.place_base(home_pose[0], home_pose)
    with pytest.raises(dmpkit.DMPError, match="spherical shoulder and wrist"):
        sr.place_base(home_pose, home_pose, robot_factory=lambda base, tool: six)
