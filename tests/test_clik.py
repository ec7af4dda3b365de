"""CLIK (dmpkit.clik, math.md §9) on the KUKA LWR 4+ model at 500 Hz: the law step by step, tracking
of a global DMP rollout, runners stepped inside the loop, position-only references, limit,
speed and workbench violations reported (never clipped), the damped inverse at singularities,
inverse kinematics for q0, and argument errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

import dmpkit
from dmpkit import DMPError, clik
from dmpkit.reference.so3 import quat_conj, quat_log, quat_mul
from dmpkit.robots import DHRobot, KukaLWR4
from dmpkit.robots.kuka_lwr4 import LWR4_ALPHA, LWR4_D

DT = 0.002  # 500 Hz, the paper's control rate

# Tolerances reached on this motion (observed: 9.1e-5 m, 6.5e-5 rad with the defaults of math.md §9
# K_p = K_o = 10 /s, lambda = 0.01; the error is the O(dt) lag of Euler integration at 500 Hz).
POS_TOL = 2e-4  # m
ORI_TOL = 2e-4  # rad


def flange_down(theta):
    """Flange pointing down (half turn about y), turned by theta about the vertical: w x y z."""
    theta = np.asarray(theta, float)
    return np.stack([0 * theta, -np.sin(theta / 2), np.cos(theta / 2), 0 * theta], axis=-1)


# A smooth synthetic 2 s demonstration in front of the robot: a reach with a 8 cm lift, turning
# the flange by 0.5 rad about the vertical.
T = np.linspace(0.0, 2.0, 1001)
_S = T / T[-1]
MJ = 10 * _S**3 - 15 * _S**4 + 6 * _S**5
Y0 = np.array([0.55, -0.2, 0.45])
GD = np.array([0.45, 0.25, 0.30])
Y = Y0 + MJ[:, None] * (GD - Y0) + 0.08 * np.sin(np.pi * MJ)[:, None] * np.array([0, 0, 1.0])
Q = flange_down(0.5 * MJ)
NEW_GOAL = np.array([0.35, 0.35, 0.25])


@pytest.fixture(scope="module")
def robot():
    return KukaLWR4()


@pytest.fixture(scope="module")
def cdmp():
    return dmpkit.CartesianDMP(n_kernels=40, formulation="global").fit(T, Y, Q)


@pytest.fixture(scope="module")
def ctraj(cdmp):
    return cdmp.rollout(Y0, NEW_GOAL, Q[0], Q[-1], dt=DT)


@pytest.fixture(scope="module")
def q0(robot, ctraj):
    return clik.initial_configuration(robot, ctraj.pos[0], ctraj.quat[0])


@pytest.fixture(scope="module")
def result(robot, q0, ctraj):
    return clik.track(robot, q0, ctraj, dt=DT)


def test_initial_configuration_reaches_the_start_pose(robot, ctraj, q0):
    p, quat = robot.fk(q0)
    assert np.linalg.norm(p - ctraj.pos[0]) < 1e-9
    assert np.linalg.norm(clik.orientation_error(ctraj.quat[0], quat)) < 1e-9
    lim = robot.joint_limits
    assert np.all(q0 > lim[:, 0]) and np.all(q0 < lim[:, 1])
    # a trajectory stands for its first pose
    np.testing.assert_array_equal(clik.initial_configuration(robot, ctraj), q0)


def test_tracks_a_global_rollout_at_500_hz(result, ctraj):
    k1 = ctraj.t.shape[0]
    assert result.q.shape == result.qdot.shape == (k1, 7)
    assert result.pos.shape == (k1, 3) and result.quat.shape == (k1, 4)
    assert result.pos_error.shape == result.ori_error.shape == (k1,)
    np.testing.assert_allclose(result.t, ctraj.t, atol=1e-12)
    np.testing.assert_array_equal(result.pos_desired, ctraj.pos)
    np.testing.assert_allclose(result.quat_desired, ctraj.quat, atol=1e-15)
    assert result.pos_error.max() < POS_TOL
    assert result.ori_error.max() < ORI_TOL
    assert result.pos_error[-1] < 1e-5 and result.ori_error[-1] < 1e-5
    assert result.violations == []
    assert result.within_limits and result.tracked and result.feasible
    assert np.all(result.peak_speed_ratio < 1)
    # achieved quaternions are signed like the desired ones
    assert np.all(np.sum(result.quat * result.quat_desired, axis=1) > 0)


def test_each_step_is_the_spec_9_law(robot, result, ctraj):
    """q̇_k = Jᵀ(JJᵀ + λ²I)⁻¹[ṗ_d + K_p(p_d − p); ω_d + K_o e_o], q_{k+1} = q_k + q̇_k dt, with
    e_o = 2 log(σ Q_d ⊗ Q̄) computed here with the reference SO(3) helpers."""
    for k in (0, 1, 137, 500, len(ctraj.t) - 1):
        qk = result.q[k]
        p, quat = robot.fk(qk)
        jac = robot.jacobian(qk)
        rel = quat_mul(ctraj.quat[k], quat_conj(quat))
        if rel[0] < 0:
            rel = -rel
        e_o = 2 * quat_log(rel)
        rhs = np.concatenate(
            [ctraj.vel[k] + 10.0 * (ctraj.pos[k] - p), ctraj.omega[k] + 10.0 * e_o]
        )
        qdot = jac.T @ np.linalg.inv(jac @ jac.T + 1e-4 * np.eye(6)) @ rhs
        np.testing.assert_allclose(result.qdot[k], qdot, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(result.pos[k], p, atol=1e-15)
        assert result.ori_error[k] == pytest.approx(np.linalg.norm(e_o), abs=1e-12)
        assert result.pos_error[k] == pytest.approx(np.linalg.norm(ctraj.pos[k] - p), abs=1e-15)
        if k + 1 < len(ctraj.t):
            np.testing.assert_allclose(result.q[k + 1], qk + DT * result.qdot[k], atol=1e-15)


def test_gains_and_damping_are_used(robot, q0, ctraj, result):
    loose = clik.track(robot, q0, ctraj, kp=2.0, ko=2.0, damping=0.05)
    assert loose.kp == 2.0 and loose.damping == 0.05
    assert loose.pos_error.max() > result.pos_error.max()
    # without feedback the Euler drift is not corrected
    open_loop = clik.track(robot, q0, ctraj, kp=0.0, ko=0.0)
    assert open_loop.pos_error[-1] > 10 * result.pos_error[-1]


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["rust", "numpy"])
def test_runner_stepped_inside_the_loop_equals_the_rollout(robot, q0, ctraj, backend):
    dmp = dmpkit.CartesianDMP(n_kernels=40, backend=backend).fit(T, Y, Q)
    traj = ctraj if backend == "rust" else dmp.rollout(Y0, NEW_GOAL, Q[0], Q[-1], dt=DT)
    run = dmp.start(Y0, NEW_GOAL, Q[0], Q[-1])
    k = len(traj.t) - 1
    by_runner = clik.track(robot, q0, run, dt=DT, steps=k)
    by_rollout = clik.track(robot, q0, traj)
    np.testing.assert_allclose(by_runner.pos_desired, traj.pos, atol=1e-12)
    np.testing.assert_allclose(by_runner.quat_desired, traj.quat, atol=1e-12)
    np.testing.assert_allclose(by_runner.q, by_rollout.q, atol=1e-10)
    np.testing.assert_allclose(by_runner.qdot, by_rollout.qdot, atol=1e-8)


def test_runner_without_step_into_and_duration(robot, q0, cdmp, ctraj):
    inner = cdmp.start(Y0, NEW_GOAL, Q[0], Q[-1])

    class Minimal:  # only step(dt) and the state properties
        def step(self, dt):
            inner.step(dt)

        pos = property(lambda self: inner.pos)
        vel = property(lambda self: inner.vel)
        quat = property(lambda self: inner.quat)
        omega = property(lambda self: inner.omega)

    res = clik.track(robot, q0, Minimal(), duration=1.0)  # dt defaults to 0.002
    assert res.q.shape == (501, 7)
    np.testing.assert_allclose(res.pos_desired, ctraj.pos[:501], atol=1e-12)


def test_position_only_trajectory_holds_an_orientation(robot, q0):
    pdmp = dmpkit.PositionDMP(n_kernels=40).fit(T, Y)
    ptraj = pdmp.rollout(Y0, NEW_GOAL, dt=DT)
    held = clik.track(robot, q0, ptraj)  # orientation of the robot at q0
    assert held.pos_error.max() < POS_TOL
    assert held.ori_error.max() < ORI_TOL and held.ori_error[-1] < 1e-5
    np.testing.assert_allclose(held.quat_desired, np.tile(robot.fk(q0)[1], (len(ptraj.t), 1)))
    # or an explicit fixed orientation (the flange turned 0.2 rad: corrected by the feedback)
    fixed = clik.track(robot, q0, ptraj, quat=flange_down(0.2))
    assert fixed.ori_error[0] == pytest.approx(0.2, abs=1e-9)
    assert fixed.ori_error[-1] < 1e-5
    # and a position runner
    run = pdmp.start(Y0, NEW_GOAL)
    by_run = clik.track(robot, q0, run, steps=len(ptraj.t) - 1)
    np.testing.assert_allclose(by_run.q, held.q, atol=1e-10)


def test_fast_motion_reports_speed_violations(robot, q0, cdmp):
    fast = cdmp.rollout(Y0, NEW_GOAL, Q[0], Q[-1], dt=DT, tau=0.3)  # 0.3 s instead of 2 s
    res = clik.track(robot, q0, fast)
    counts = res.counts
    assert counts["velocity_limit"] > 0 and counts["joint_limit"] == 0
    assert not res.within_limits and not res.feasible
    vlim = robot.velocity_limits
    # nothing clipped: the commanded speeds exceed the limits, and every excess is a record
    ratio = np.abs(res.qdot) / vlim
    assert ratio.max() > 1.5
    np.testing.assert_allclose(res.speed_ratio, ratio)
    assert res.peak_speed_ratio.max() == pytest.approx(ratio.max())
    flagged = np.zeros_like(ratio, dtype=bool)
    for viol in res.violations:
        assert viol.kind == "velocity_limit"
        i = viol.joint
        assert abs(viol.value) > viol.limit == pytest.approx(vlim[i])
        assert viol.excess > 0
        a = int(round(viol.time / DT))
        b = int(round(viol.end_time / DT))
        assert b - a + 1 == viol.samples
        assert viol.time <= viol.peak_time <= viol.end_time
        assert res.qdot[int(round(viol.peak_time / DT)), i] == viol.value
        assert np.all(ratio[a : b + 1, i] > 1)
        flagged[a : b + 1, i] = True
    np.testing.assert_array_equal(flagged, ratio > 1)  # every violating sample, in one run each
    times = [viol.time for viol in res.violations]
    assert times == sorted(times)
    summary = res.summary()
    json.dumps(summary)
    assert summary["feasible"] is False
    assert summary["counts"]["velocity_limit"] == counts["velocity_limit"]
    assert summary["peak_speed_ratio"] == pytest.approx(ratio.max())
    assert "NOT FEASIBLE" in res.report() and "velocity_limit" in res.report()


def test_joint_limit_violations_are_reported_not_clipped(q0, ctraj):
    # The LWR geometry with a narrow range on joint 1: the motion (which turns the base by
    # about 0.9 rad) leaves it; CLIK goes on, the excursion is recorded at t_{k+1}.
    lim = KukaLWR4().joint_limits.copy()
    lim[0] = (q0[0] - 0.2, q0[0] + 0.2)
    narrow = DHRobot(LWR4_D, [0] * 7, LWR4_ALPHA, lim, KukaLWR4().velocity_limits)
    res = clik.track(narrow, q0, ctraj)
    viols = [viol for viol in res.violations if viol.kind == "joint_limit"]
    assert len(viols) == 1
    viol = viols[0]
    assert viol.joint == 0
    bound = lim[0, 1] if viol.value > q0[0] else lim[0, 0]
    assert viol.limit == bound
    k = int(np.argmax((res.q[:, 0] > lim[0, 1]) | (res.q[:, 0] < lim[0, 0])))
    assert viol.time == pytest.approx(res.t[k])
    assert abs(viol.value - q0[0]) == pytest.approx(np.max(np.abs(res.q[:, 0] - q0[0])))
    assert viol.excess > 0.1  # well beyond: not clipped
    assert res.tracked  # the arm still followed the motion
    assert not res.feasible
    assert res.summary()["max_joint_limit_excess"] == pytest.approx(viol.excess)


def test_workbench_violations(robot, q0, ctraj):
    plane_z = 0.28  # the rollout goes down to 0.25 m
    res = clik.track(robot, q0, ctraj, workbench=((0, 0, plane_z), (0, 0, 2.0)))
    np.testing.assert_allclose(res.workbench_height, res.pos[:, 2] - plane_z, atol=1e-15)
    viols = [viol for viol in res.violations if viol.kind == "workbench"]
    assert len(viols) == 1
    viol = viols[0]
    assert viol.joint is None and viol.limit == 0.0
    assert viol.value == pytest.approx(res.workbench_height.min())
    assert viol.value < -0.02
    first = int(np.argmax(res.workbench_height < 0))
    assert viol.time == pytest.approx(res.t[first])
    assert res.counts == {"joint_limit": 0, "velocity_limit": 0, "workbench": 1}
    assert res.summary()["min_workbench_height"] == pytest.approx(viol.value)
    # a plane below the motion: nothing to report
    ok = clik.track(robot, q0, ctraj, workbench=((0, 0, 0.1), (0, 0, 1)))
    assert ok.feasible and ok.workbench_height.min() > 0.1


# ---------------------------------------------------------------------------------------------
# singular configurations


def test_damped_pinv_is_bounded_at_a_singular_configuration(robot):
    jac = robot.jacobian(np.zeros(7))  # stretched straight up: singular
    s = np.linalg.svd(jac, compute_uv=False)
    assert s[-1] < 1e-12
    for lam in (0.01, 0.1):
        jp = clik.damped_pinv(jac, lam)
        assert jp.shape == (7, 6) and np.all(np.isfinite(jp))
        assert np.linalg.norm(jp, 2) <= 1 / (2 * lam) * (1 + 1e-12)
    # with no damping it is the Moore-Penrose inverse where J has full row rank
    j2 = robot.jacobian(robot.home)
    np.testing.assert_allclose(clik.damped_pinv(j2, 0.0), np.linalg.pinv(j2), atol=1e-10)
    with pytest.raises(DMPError, match="damping > 0"):
        clik.damped_pinv(jac, 0.0)


def _line(p0, delta, k1=1501, t_move=2.0):
    """Smoothstep from p0 to p0 + delta over t_move seconds, then at rest (samples at DT)."""
    t = np.arange(k1) * DT
    u = np.clip(t / t_move, 0.0, 1.0)
    s = u**2 * (3 - 2 * u)
    sd = np.where(t < t_move, 6 * u * (1 - u) / t_move, 0.0)
    pos = p0 + s[:, None] * delta
    vel = sd[:, None] * delta
    return dmpkit.PositionTrajectory(t, pos, vel, 0 * vel, np.exp(-t))


def test_clik_leaves_a_singular_start_configuration(robot):
    q_sing = np.zeros(7)  # stretched straight up: the Jacobian loses rank
    assert np.linalg.svd(robot.jacobian(q_sing), compute_uv=False)[-1] < 1e-12
    p0, quat0 = robot.fk(q_sing)
    traj = _line(p0, np.array([0.1, 0.1, -0.3]))  # forward, sideways and down, flange up
    res = clik.track(robot, q_sing, traj, quat=quat0)
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.qdot))
    # the damped inverse bounds the joint speeds by |rhs| / (2 lambda) at every step
    for k in range(0, 200, 7):
        p, quat = robot.fk(res.q[k])
        e_o = clik.orientation_error(quat0, quat)
        rhs = np.concatenate([traj.vel[k] + 10 * (traj.pos[k] - p), 10 * e_o])
        assert np.linalg.norm(res.qdot[k]) <= np.linalg.norm(rhs) / (2 * 0.01) * (1 + 1e-9)
    assert res.pos_error.max() < 5e-3  # a short lag while leaving the singularity
    assert res.pos_error[-1] < 1e-4 and res.ori_error[-1] < 1e-4
    assert np.linalg.svd(robot.jacobian(res.q[-1]), compute_uv=False)[-1] > 0.1
    # near the singularity the law asks for fast joint motion: reported, not hidden
    assert res.counts["velocity_limit"] > 0
    assert res.peak_speed_ratio.max() > 1


def test_clik_reports_an_unreachable_motion(robot):
    q_sing = np.zeros(7)
    p0, quat0 = robot.fk(q_sing)
    traj = _line(
        p0, np.array([0.0, 0.0, 0.1]), k1=601, t_move=1.0
    )  # 10 cm beyond the stretched arm
    res = clik.track(robot, q_sing, traj, quat=quat0)
    assert np.all(np.isfinite(res.q)) and np.all(np.abs(res.qdot) < 1e-9)
    assert not res.tracked and not res.feasible
    assert res.pos_error[-1] == pytest.approx(0.1, abs=1e-9)
    assert "NOT FEASIBLE" in res.report() and "tracking" in res.report()
    with pytest.raises(DMPError, match="damping > 0"):
        clik.track(robot, q_sing, traj, quat=quat0, damping=0.0)


# ---------------------------------------------------------------------------------------------
# helpers and errors


def test_orientation_error():
    a = flange_down(0.3)
    b = flange_down(-0.1)
    e = clik.orientation_error(a, b)
    np.testing.assert_allclose(e, [0, 0, 0.4], atol=1e-15)  # world-frame, about +z
    np.testing.assert_allclose(clik.orientation_error(a, -b), e, atol=1e-15)  # sign-free
    np.testing.assert_allclose(clik.orientation_error(-a, b), e, atol=1e-15)
    np.testing.assert_allclose(clik.orientation_error(a, a), 0.0, atol=1e-15)


def test_initial_configuration_errors(robot):
    with pytest.raises(DMPError, match="out of reach"):
        clik.initial_configuration(robot, [2.0, 0.0, 0.5], [1, 0, 0, 0], restarts=2)
    with pytest.raises(DMPError, match="quat"):
        clik.initial_configuration(robot, [0.5, 0.0, 0.5])
    # an explicit seed and random restarts also find a solution
    q = clik.initial_configuration(robot, [0.4, 0.3, 0.5], flange_down(1.0), q_seed=np.zeros(7))
    p, quat = robot.fk(q)
    assert np.linalg.norm(p - [0.4, 0.3, 0.5]) < 1e-9


def test_argument_errors(robot, q0, ctraj, cdmp):
    with pytest.raises(DMPError, match=r"q0: expected shape \(7,\), got \(6,\)"):
        clik.track(robot, q0[:6], ctraj)
    with pytest.raises(DMPError, match="dt must be a finite number > 0"):
        clik.track(robot, q0, ctraj, dt=0.0)
    with pytest.raises(DMPError, match="differs from the trajectory's sample spacing"):
        clik.track(robot, q0, ctraj, dt=0.001)
    with pytest.raises(DMPError, match="kp must be"):
        clik.track(robot, q0, ctraj, kp=-1.0)
    with pytest.raises(DMPError, match="workbench"):
        clik.track(robot, q0, ctraj, workbench=(0, 0, 1))
    with pytest.raises(DMPError, match="non-zero"):
        clik.track(robot, q0, ctraj, workbench=((0, 0, 0), (0, 0, 0)))
    with pytest.raises(DMPError, match="only for position-only"):
        clik.track(robot, q0, ctraj, quat=[1, 0, 0, 0])
    with pytest.raises(DMPError, match="steps/duration are for runners"):
        clik.track(robot, q0, ctraj, steps=10)
    with pytest.raises(DMPError, match="has no attribute 't'"):
        clik.track(robot, q0, object())
    run = cdmp.start(Y0, NEW_GOAL, Q[0], Q[-1])
    with pytest.raises(DMPError, match="a runner has no end"):
        clik.track(robot, q0, run)
    with pytest.raises(DMPError, match="steps must be an integer"):
        clik.track(robot, q0, run, steps=0)
    uneven = dmpkit.CartesianTrajectory(
        np.r_[ctraj.t[:-1], ctraj.t[-1] + 0.001],
        *[
            getattr(ctraj, f)
            for f in ("pos", "vel", "acc", "quat", "omega", "omega_dot", "phase", "error")
        ],
    )
    with pytest.raises(DMPError, match="equally spaced"):
        clik.track(robot, q0, uneven)
    pdmp = dmpkit.PositionDMP(n_kernels=10).fit(T, Y)
    batch = pdmp.rollout_batch(np.tile(Y0, (2, 1)), np.tile(NEW_GOAL, (2, 1)))
    with pytest.raises(DMPError, match="batch"):
        clik.track(robot, q0, batch)
    with pytest.raises(DMPError, match="robot"):
        clik.track(object(), q0, ctraj)


def test_violation_runs_helper():
    from dmpkit.clik import _runs

    assert _runs(np.array([False, False])) == []
    assert _runs(np.array([True, True, False, True, False, False, True])) == [
        (0, 2),
        (3, 4),
        (6, 7),
    ]
