"""A Cartesian DMP in a 500 Hz control loop
========================================

Step a Cartesian DMP inside a (simulated) 500 Hz control loop and move the goal half way.

``run.step_into(dt, state)`` advances one step without allocating and writes
``pos (3), vel (3), acc (3), quat (4, w x y z), omega (3), omega_dot (3), phase`` into ``state``;
``run.set_goal`` changes position and orientation goals with position, velocity, orientation and
angular velocity continuous (math.md §7).
"""

import numpy as np

import dmpkit
from dmpkit.scenarios import load_demo

demo = load_demo("pouring")
dmp = dmpkit.CartesianDMP(n_kernels=80, alpha_z=40.0, beta_z=10.0)
dmp.fit(demo.t, demo.pos, demo.quat)

run = dmp.start(demo.pos[0], demo.pos[-1], demo.quat[0], demo.quat[-1])
state = np.zeros(20)
dt, steps = 0.002, int(round(demo.t[-1] / 0.002))
new_goal = demo.pos[-1] + [0.1, -0.05, 0.0]
for k in range(steps):
    if k == steps // 2:
        before = state.copy()
        run.set_goal(new_goal, demo.quat[-1])
    run.step_into(dt, state)
    if k == steps // 2:
        jump = np.linalg.norm(state[:3] - before[:3])
        print(f"goal changed at t = {run.t:.3f} s; position moved {jump * 1e3:.2f} mm in that step")
for _ in range(3 * steps):  # let it settle
    run.step_into(dt, state)
print(f"final distance to the new goal: {np.linalg.norm(state[:3] - new_goal):.2e} m")
