"""Three formulations, one demonstration
=====================================

Train the three formulations on one demonstration and execute them to a new start and goal.

The demonstration is the paper's free-space reach (shipped with dmpkit). ``global`` keeps its
shape (rotated and scaled as a whole); ``original`` stretches each axis by its own ratio; ``bio``
keeps the forcing unscaled, so the shape bends for large changes.
"""

import numpy as np

import dmpkit
from dmpkit.metrics import shape_distortion
from dmpkit.scenarios import load_demo

demo = load_demo("free")  # t (T,), pos (T, 3), quat (T, 4) w x y z
start, goal = np.array([-0.1, 0.0, 0.05]), np.array([0.4, 0.05, 0.7])

for formulation in dmpkit.FORMULATIONS:
    dmp = dmpkit.PositionDMP(n_kernels=100, alpha_z=80.0, beta_z=20.0, formulation=formulation)
    dmp.fit(demo.t, demo.pos)
    traj = dmp.rollout(start, goal, dt=0.002, rotation=dmpkit.Workbench(normal=(0, 0, 1)))
    miss = np.linalg.norm(traj.pos[-1] - goal)
    distortion = shape_distortion(demo.pos, traj.pos)
    print(f"{formulation:>8}: ends {miss:.1e} m from the goal, shape distortion {distortion:.4f}")
