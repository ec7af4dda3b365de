"""The KUKA LWR 4+ as a Denavit-Hartenberg arm (:class:`dmpkit.robots.dh.DHRobot`).

Forward kinematics and the geometric Jacobian are computed in closed form from the joint frames
(no finite differences): with ``z_{i-1}``, ``o_{i-1}`` the axis and origin of joint ``i`` in the
world frame and ``p`` the end-effector position, column ``i`` of the Jacobian is
``[z_{i-1} x (p - o_{i-1}); z_{i-1}]`` (revolute joints; Siciliano et al., *Robotics: Modelling,
Planning and Control*, 2009, eq. 3.30). Linear rows first, world frame, as ``dmpkit.clik`` expects.
Quaternions are scalar first, ``w, x, y, z``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .dh import DHRobot

__all__ = ["KukaLWR4"]

_DEG = math.pi / 180.0

# --- KUKA LWR 4+ --------------------------------------------------------------------------------
# Geometry (m), standard DH. The kinematic chain is the one of the manufacturer's drawing as
# reproduced in two independent ROS descriptions of the LWR 4+ (the KUKA "LBR 4+" specification
# itself is not public; we could not read it):
#   * CentroEPiaggio/kuka-lwr, lwr_description/model/kuka_lwr.urdf.xacro: joint origins at z =
#     0.11 + 0.2005 (base to shoulder), 0.20 + 0.20 (upper arm), 0.20 + 0.19 (forearm), 0.078
#     (wrist to flange);
#   * kuka-isir/rtt_lwr, lwr_description/urdf/lwr.urdf.xacro: 0.102 + 0.2085, 0.1915 + 0.2085,
#     0.1915 + 0.1985, 0.078.
# Both give base height 0.3105, arm links 0.40 and 0.39, flange 0.078, all axes intersecting
# (a = 0), the same DH table as Peter Corke's RTB lwr model and A. De Luca's exercise
# "09_Exercise_DH_KukaLWR4" (Sapienza, Robotics 1). Twists alternate so that at q = 0 the arm
# points straight up and every joint axis coincides in sign with the URDF axes
# (z, -y, z, y, z, -y, z); the flange frame at q = 0 is the base frame lifted by 1.1785 m.
LWR4_BASE_HEIGHT = 0.3105  # base mounting plane to shoulder (axes 1, 2 intersection)
LWR4_UPPER_ARM = 0.40  # shoulder to elbow
LWR4_FOREARM = 0.39  # elbow to wrist (axes 5, 6 intersection)
LWR4_FLANGE = 0.078  # wrist to tool flange
LWR4_D = (LWR4_BASE_HEIGHT, 0.0, LWR4_UPPER_ARM, 0.0, LWR4_FOREARM, 0.0, LWR4_FLANGE)
LWR4_A = (0.0,) * 7
LWR4_ALPHA = (math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, math.pi / 2, -math.pi / 2, 0.0)
# Joint ranges (A1, A2, E1, A3, A4, A5, A6 in KUKA's naming): +-170, +-120, +-170, +-120, +-170,
# +-120, +-170 deg, KUKA LBR 4+ data as in both URDFs above.
LWR4_JOINT_LIMITS_DEG = (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0)
# Maximum joint speeds (deg/s) of the KUKA LWR 4+ data sheet as transcribed in
# CentroEPiaggio/kuka-lwr (lwr_description/model/kuka_lwr.urdf.xacro, <limit velocity=...>):
# 110, 110, 128, 128, 204, 184, 184. (kuka-isir/rtt_lwr uses lower, rounded values, 112.5 and
# 180 deg/s; we take the larger, manufacturer figures, so a reported violation is a real one.)
LWR4_SPEED_LIMITS_DEG = (110.0, 110.0, 128.0, 128.0, 204.0, 184.0, 184.0)
# A bent, well-conditioned posture (elbow up, flange pointing down, in front of the robot):
# the default seed of dmpkit.clik.initial_configuration. Not a KUKA figure.
LWR4_HOME = (0.0, -0.5, 0.0, 1.5, 0.0, -1.14, 0.0)


class KukaLWR4(DHRobot):
    """The KUKA LWR 4+ (7 revolute joints), the robot of Koutras & Doulgeri (2020), section VI.

    Standard DH table (``a = 0`` for every link; values and sources in the module comments):

    ====  =========  ======  ==========  ======================  ===============
    link  d (m)      a (m)   alpha       joint range             max speed
    ====  =========  ======  ==========  ======================  ===============
    1     0.3105     0       +pi/2       +-170 deg               110 deg/s
    2     0          0       -pi/2       +-120 deg               110 deg/s
    3     0.40       0       -pi/2       +-170 deg               128 deg/s
    4     0          0       +pi/2       +-120 deg               128 deg/s
    5     0.39       0       +pi/2       +-170 deg               204 deg/s
    6     0          0       -pi/2       +-120 deg               184 deg/s
    7     0.078      0       0           +-170 deg               184 deg/s
    ====  =========  ======  ==========  ======================  ===============

    The base frame is the robot's mounting plane (z up); the end effector is the tool flange
    unless ``tool`` is given.

    Parameters
    ----------
    base : array_like, shape (4, 4) or (3,), optional
        World pose of the mounting plane (e.g. ``(0, 0, 0.8)`` for a robot on a table).
    tool : array_like, shape (4, 4) or (3,), optional
        Tool centre point in the flange frame.

    Examples
    --------
    >>> import numpy as np
    >>> from dmpkit.robots import KukaLWR4
    >>> robot = KukaLWR4()
    >>> p, Q = robot.fk(np.zeros(7))
    >>> p.round(4).tolist(), Q.tolist()
    ([0.0, 0.0, 1.1785], [1.0, 0.0, 0.0, 0.0])
    """

    def __init__(self, *, base: Any = None, tool: Any = None) -> None:
        lim = np.array(LWR4_JOINT_LIMITS_DEG) * _DEG
        super().__init__(
            LWR4_D,
            LWR4_A,
            LWR4_ALPHA,
            np.stack([-lim, lim], axis=1),
            np.array(LWR4_SPEED_LIMITS_DEG) * _DEG,
            base=base,
            tool=tool,
            home=LWR4_HOME,
            name="KUKA LWR 4+",
        )
