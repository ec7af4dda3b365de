"""The compiled CLIK loop of DH arms equals the NumPy loop (the same law, math.md §9) on every
output, for the LWR 4+ with and without a base and tool, a generic DH arm with link lengths and
offsets, speed clipping, and position-only references; robots with their own kinematics and
runners keep the NumPy loop."""

from __future__ import annotations

import numpy as np
import pytest

import dmpkit
from dmpkit import DMPError, clik
from dmpkit.clik import loop
from dmpkit.robots import DHRobot, KukaLWR4

#: Both loops compute the same floating-point expressions in a different order (a 6 x 6
#: Cholesky solve here, LAPACK's LU in NumPy): over a few thousand steps of a stable
#: closed loop the joint angles agree to round-off growth, far below anything physical.
PARITY = 1e-9

FIELDS = ("q", "qdot", "pos", "quat", "pos_error", "ori_error", "speed_ratio")


def numpy_track(*args, **kw):
    """``clik.track`` forced onto the NumPy loop."""
    saved = loop._compiled_arm
    loop._compiled_arm = lambda robot: None
    try:
        return clik.track(*args, **kw)
    finally:
        loop._compiled_arm = saved


def _reach(speed: float = 1.0):
    t = np.linspace(0.0, 2.0, 501)
    s = t / t[-1]
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    y = np.array([0.5, -0.2, 0.45]) + mj[:, None] * np.array([-0.1, 0.4, -0.1])
    th = 0.5 * mj
    q = np.stack([0 * th, -np.sin(th / 2), np.cos(th / 2), 0 * th], axis=1)
    dmp = dmpkit.CartesianDMP(n_kernels=30).fit(t / speed, y, q)
    return dmp.rollout(y[0], [0.35, 0.3, 0.3], q[0], q[-1], dt=0.002)


def _same(a, b):
    for f in FIELDS:
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0, atol=PARITY, err_msg=f)
    assert a.counts == b.counts and a.feasible == b.feasible
    assert [(x.kind, x.joint, x.start, x.end) for x in a.violations] == [
        (x.kind, x.joint, x.start, x.end) for x in b.violations
    ]


ROBOTS = {
    "lwr4": KukaLWR4(),
    "lwr4_base_tool": KukaLWR4(base=(0.1, -0.2, 0.05), tool=(0.0, 0.02, 0.12)),
    "generic": DHRobot(
        [0.34, 0.0, 0.40, 0.0, 0.40, 0.0, 0.126],
        [0.0, 0.02, 0.0, -0.03, 0.0, 0.01, 0.0],
        [-np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, np.pi / 2, 0.0],
        np.tile([-2.9, 2.9], (7, 1)),
        np.full(7, 1.7),
        offset=[0.0, 0.1, 0.0, -0.05, 0.0, 0.0, 0.2],
        name="generic",
    ),
}


@pytest.mark.parametrize("name", sorted(ROBOTS))
@pytest.mark.parametrize("clip_speed", [False, True])
def test_compiled_loop_equals_the_numpy_loop(name, clip_speed):
    robot = ROBOTS[name]
    traj = _reach(speed=4.0 if clip_speed else 1.0)  # fast enough to need clipping
    q0 = clik.initial_configuration(robot, traj.pos[0], traj.quat[0])
    assert loop._compiled_arm(robot) is not None
    a = clik.track(robot, q0, traj, clip_speed=clip_speed, workbench=((0, 0, 0.1), (0, 0, 1)))
    b = numpy_track(robot, q0, traj, clip_speed=clip_speed, workbench=((0, 0, 0.1), (0, 0, 1)))
    _same(a, b)
    if clip_speed:
        assert a.speed_ratio.max() <= 1.0
        assert b.speed_ratio.max() <= 1.0


def test_a_position_only_trajectory_uses_the_compiled_loop_too():
    robot = KukaLWR4()
    traj = _reach()
    pos_only = dmpkit.PositionTrajectory(traj.t, traj.pos, traj.vel, traj.acc, traj.phase)
    q0 = clik.initial_configuration(robot, traj.pos[0], traj.quat[0])
    _same(clik.track(robot, q0, pos_only), numpy_track(robot, q0, pos_only))


def test_robots_with_their_own_kinematics_keep_the_numpy_loop():
    class Twisted(DHRobot):
        def fk_jacobian(self, q):
            return super().fk_jacobian(q)

    lwr = KukaLWR4()
    twisted = Twisted(
        lwr._d, lwr._a, lwr._alpha, lwr.joint_limits, lwr.velocity_limits, name="twisted"
    )
    assert loop._compiled_arm(twisted) is None
    assert loop._compiled_arm(object()) is None


def test_a_singular_undamped_configuration_is_an_error_in_both_loops():
    robot = KukaLWR4()
    traj = _reach()
    q_straight = np.zeros(7)  # arm stretched up: J J^T singular
    with pytest.raises(DMPError, match="singular"):
        clik.track(robot, q_straight, traj, damping=0.0)
    with pytest.raises(DMPError, match="singular"):
        numpy_track(robot, q_straight, traj, damping=0.0)
