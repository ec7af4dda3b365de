"""A user's script, type-checked with ``mypy --strict`` in CI (``.ci/run``): the public API's
types must let correct code pass and catch the mistakes below (see test_typing.py)."""

from __future__ import annotations

import numpy as np

import dmpkit
from dmpkit import layout
from dmpkit.runners import CartesianRunner, OrientationRunner, PointRunner

t = np.linspace(0.0, 1.0, 201)
s = t**3 * (10 - 15 * t + 6 * t**2)
y = np.stack([s, 0.5 * s, 0.2 * np.sin(np.pi * s) + 0.1 * s], axis=1)
q = np.stack([np.cos(0.3 * s), 0 * s, np.sin(0.3 * s), 0 * s], axis=1)

dmp = dmpkit.PositionDMP(n_kernels=20, formulation="global", train="lwr").fit(t, y)
traj: dmpkit.Trajectory = dmp.rollout(y[0], y[-1], dt=0.002, integrator="rk4")
run: PointRunner = dmp.start(y[0], y[-1], phase_stop=1e3, goal_filter=10.0)
buf = np.zeros(layout.POSITION.size)
for _ in range(10):
    run.step_into(0.002, buf, actual=run.pos)
phase: float = run.phase
goal = run.current_goal

ori = dmpkit.OrientationDMP(n_kernels=20).fit(t, q)
orun: OrientationRunner = ori.start(q[0], q[-1], branch="short")
orun.step(0.002, actual_q=q[0])

cart = dmpkit.CartesianDMP(n_kernels=20, backend="numpy").fit(t, y, q)
crun: CartesianRunner = cart.start(y[0], y[-1], q[0], q[-1], obstacles=dmpkit.Obstacles([y[100]]))
crun.step(0.002, y=crun.pos, q=crun.quat)
model = dmpkit.loads(cart.to_json())
print(type(model).__name__, phase, goal.shape, traj.pos.shape)

# a joint-space DMP: n_dims is an int after the fit, so buffers are sized without a cast
joints = dmpkit.DMP(n_kernels=20).fit(t, np.stack([s, -s], axis=1))
jbuf = np.zeros(3 * joints.n_dims + 1)
jrun: PointRunner = joints.start([0.0, 0.0], [1.0, -1.0])
jrun.step_into(0.002, jbuf)
# with_weights keeps the model's class
moved: dmpkit.PositionDMP = dmp.with_weights(dmp.weights * 1.1)
cmoved: dmpkit.CartesianDMP = cart.with_weights(orientation=cart.orientation_weights)
n: int = dmp.n_kernels
print(jbuf.shape, moved.n_dims, cmoved.fitted, n)
