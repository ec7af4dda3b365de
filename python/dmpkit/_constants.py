"""Thresholds fixed by docs/math.md, one name each (mirrored in
rust/dmpkit-core/src/constants.rs)."""

from __future__ import annotations

#: Smallest admissible quaternion norm before normalisation (math.md §1).
QUAT_MIN_NORM = 1e-6
#: Below this angle the J_l / J_l^-1 / omega_dot coefficients use their series (math.md §1).
SERIES_ANGLE = 0.1
#: `original`: a demo coordinate with |Δ_j| <= this * ||Δ|| cannot be encoded (math.md §6).
ORIGINAL_REFUSE_REL = 1e-6
#: `original`: warn when |Δ_j| < this * ||Δ|| (the coordinate is amplified > 100x) (math.md §6).
ORIGINAL_WARN_REL = 1e-2
#: `global`: refuse a demo with ||Δ|| <= this * max_k ||y_k - y_0|| (math.md §6), and an execution
#: with ||g - y_0|| <= this * ||Δ|| (math.md §7).
GLOBAL_REFUSE_REL = 1e-6
#: `free` R_g: n_d and n are treated as parallel when ||n_d x n|| <= this (math.md §5).
FREE_PARALLEL_TOL = 1e-12
#: `workbench` R_g: identity when ||n - n_d|| <= this (math.md §5).
WORKBENCH_IDENTITY_TOL = 1e-12
#: `workbench` R_g: fall back to `free` when ||(I - p p^T) p_W|| <= this (math.md §5).
WORKBENCH_FALLBACK_TOL = 1e-9
#: `planar` R_g: a plane normal whose projection is <= this * its norm is an error (math.md §5).
PLANAR_PROJECTION_TOL = 1e-6
#: `planar` R_g: |p_d^T A| <= this * sum_k ||y_k - y_0|| ||y_{k+1} - y_k|| means the demo's turning
#: sense is undefined (a straight line): the caller must give `demo_normal` (math.md §5,
#: "round-off").
PLANAR_TURN_TOL = 1e-12
#: `custom` R_g: max|R^T R - I| and |det R - 1| must be <= this (math.md §5).
CUSTOM_ORTHONORMAL_TOL = 1e-9
#: `custom` R_g: ||R n_d - n|| must be <= this (math.md §5).
CUSTOM_DIRECTION_TOL = 1e-6
#: Largest orientation error ||e_Q|| (rad) an execution may reach: beyond it exp(-e_Q/2) no
#: longer resolves the rotation to 1e-10 rad, so the quaternion output would be finite garbage.
ORIENTATION_ERROR_MAX = 1e6
#: `train="ls"` without ridge: warn when cond(Φ) exceeds this (math.md §6). Evenly spread samples
#: give 200-700 with the default kernel width, at most 1e6 up to kernel_width = 2; beyond it a
#: relative error of 1e-8 in the targets can move the weights by their own size, so they are no
#: longer determined by the demonstration.
ILL_CONDITIONED_COND = 1e8
#: Kernels with shifted activation below this may be skipped in the forcing sum (math.md §2).
KERNEL_NEGLIGIBLE = 1e-16

#: Largest number of samples a whole-trajectory call returns; longer runs step a runner.
MAX_ROLLOUT_SAMPLES = 50_000_000
#: Largest number of kernels accepted.
MAX_KERNELS = 1_000_000
#: A demonstration time step below this fraction of the median step is refused: numerical
#: derivatives over it amplify the position noise by the inverse ratio (a 1 ns step in a 500 Hz
#: log turns millimetres into kilometres).
MIN_STEP_REL = 1e-3
#: Default bound on the bytes one call may allocate for its result or work arrays (2 GiB);
#: adjustable with ``dmpkit.set_memory_limit``.
DEFAULT_MEMORY_LIMIT = 2 << 30
#: Largest model file a reader accepts (a model at the kernel limit is about 0.4 GB of JSON).
MAX_MODEL_FILE_BYTES = 512 << 20

FORMULATIONS = ("original", "bio", "global")
TRAIN_METHODS = ("lwr", "ls")
INTEGRATORS = ("euler", "rk4")
BRANCHES = ("demo", "short", "long")
INITIAL_VELOCITIES = ("zero", "demo")
