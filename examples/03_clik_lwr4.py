"""CLIK on the KUKA LWR 4+
=======================

Train a Cartesian DMP on one demonstration, execute it to a new goal on the KUKA LWR 4+ through
closed-loop inverse kinematics at 500 Hz, and ask whether the robot can do it.

Run: ``python examples/03_clik_lwr4.py``
"""

from __future__ import annotations

import numpy as np

import dmpkit
from dmpkit import clik
from dmpkit.robots import KukaLWR4

# A smooth 2 s demonstration in front of the robot (metres, base frame): a reach with an 8 cm
# lift; the flange points down and turns 0.5 rad about the vertical. Quaternions are w, x, y, z.
t = np.linspace(0.0, 2.0, 1001)
s = 10 * (t / 2) ** 3 - 15 * (t / 2) ** 4 + 6 * (t / 2) ** 5
start, demo_goal = np.array([0.55, -0.2, 0.45]), np.array([0.45, 0.25, 0.30])
y = start + s[:, None] * (demo_goal - start) + 0.08 * np.sin(np.pi * s)[:, None] * [0, 0, 1]
th = 0.5 * s
q = np.stack([0 * th, -np.sin(th / 2), np.cos(th / 2), 0 * th], axis=1)

robot = KukaLWR4()
new_goal = [0.35, 0.35, 0.25]
table = ((0.0, 0.0, 0.2), (0.0, 0.0, 1.0))  # a workbench plane 20 cm above the robot's base

for formulation in ("original", "bio", "global"):
    try:
        dmp = dmpkit.CartesianDMP(n_kernels=50, formulation=formulation).fit(t, y, q)
    except dmpkit.DMPError as err:  # 'original' cannot learn a turn about one axis only
        print(f"{formulation:>8}: cannot encode the demonstration ({str(err).split(';')[0]})")
        continue
    for label, tau in (("demo speed", None), ("5x faster", 0.4)):
        ctraj = dmp.rollout(start, new_goal, q[0], q[-1], dt=0.002, tau=tau)
        q0 = clik.initial_configuration(robot, ctraj)  # IK to the DMP's start pose
        res = clik.track(robot, q0, ctraj, workbench=table)
        print(f"{formulation:>8}, {label}: {res.report()}")
