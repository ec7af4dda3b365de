"""Every bad input to the public API is refused with a clear :class:`dmpkit.DMPError` (a
``ValueError``) naming the argument or the reason, on both backends; nothing else escapes (in
particular never a ``pyo3_runtime.PanicException``). The compiled engines are also called
directly with bad arguments."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from helpers import (
    BACKENDS,
    BUMP,
    MJ,
    Q0,
    QG,
    Y0,
    C,
    G,
    O,
    P,
    Q,
    T,
    Y,
    fitted,
    params,
    qexp,
    qmul,
    raw_opts,
)

import dmpkit
from dmpkit import _core

# The sign-flipped demo is made sign-continuous before anything else, so the two fits see the
# same numbers; any difference would be round-off in the normalisation (observed exactly 0).
SIGN_FLIP_TOL = 1e-12

NAN, INF = float("nan"), float("inf")


def fp(b):
    return fitted("position", b)


def fo(b):
    return fitted("orientation", b)


def fc(b):
    return fitted("cartesian", b)


def with_value(a, index, value):
    a = np.array(a, dtype=float)
    a[index] = value
    return a


_LINE: dict = {}


def straight_line_dmp(b):
    """A DMP fitted on a straight-line demo (no plane, no turning sense)."""
    if b not in _LINE:
        _LINE[b] = P(b).fit(T, Y0 + MJ[:, None] * (G - Y0))
    return _LINE[b]


def orientation_demo_with_zero_error_coordinate():
    """A demo whose initial error e_Q,0,d = 2 log(Q_g,d ⊗ Q̄_0) has z = 0 (to round-off)."""
    e0 = np.array([0.6, -0.5, 0.0])
    e = (1 - MJ)[:, None] * e0 + 0.1 * BUMP[:, None] * np.array([1.0, 1.0, 1.0])
    return qmul(qexp(-e / 2), QG)


ORI_ZERO_Z = orientation_demo_with_zero_error_coordinate()

# (id, call(backend), regex the message must match), grouped by kind of input.
CASES: list = []


def case(name, regex, fn, bug=None):
    """Register a bad input; ``bug`` (a reason) marks a known library bug as strict xfail."""
    marks = [pytest.mark.xfail(strict=True, reason=bug)] if bug else []
    CASES.append(pytest.param(fn, regex, id=name, marks=marks))


# -- NaN and inf -------------------------------------------------------------------------------
for bad, tag in ((NAN, "nan"), (INF, "inf"), (-INF, "-inf")):
    case(f"t-{tag}", r"^t: contains NaN or inf", lambda b, x=bad: P(b).fit(with_value(T, 5, x), Y))
    case(
        f"y-{tag}",
        r"^y: contains NaN or inf \(first at index \(7, 1\)\)",
        lambda b, x=bad: P(b).fit(T, with_value(Y, (7, 1), x)),
    )
    case(f"q-{tag}", r"^q: contains NaN or inf", lambda b, x=bad: O(b).fit(T, with_value(Q, 3, x)))
    case(
        f"cartesian-q-{tag}",
        r"^q: contains NaN or inf",
        lambda b, x=bad: C(b).fit(T, Y, with_value(Q, (4, 2), x)),
    )
    case(
        f"y_dot-{tag}",
        r"^y_dot: contains NaN or inf",
        lambda b, x=bad: P(b).fit(T, Y, y_dot=with_value(np.zeros_like(Y), 0, x)),
    )
    case(
        f"y_ddot-{tag}",
        r"^y_ddot: contains NaN or inf",
        lambda b, x=bad: P(b).fit(T, Y, y_ddot=with_value(np.zeros_like(Y), 0, x)),
    )
    case(
        f"start-{tag}",
        r"^start: contains NaN or inf",
        lambda b, x=bad: fp(b).rollout(with_value(Y0, 2, x), G),
    )
    case(
        f"goal-{tag}",
        r"^goal: contains NaN or inf",
        lambda b, x=bad: fp(b).rollout(Y0, with_value(G, 0, x)),
    )
    case(
        f"runner-start-{tag}",
        r"^start: contains NaN or inf",
        lambda b, x=bad: fp(b).start(with_value(Y0, 2, x), G),
    )
    case(
        f"q_start-{tag}",
        r"^q_start: contains NaN or inf",
        lambda b, x=bad: fo(b).rollout(with_value(Q0, 0, x), QG),
    )
    case(
        f"q_goal-{tag}",
        r"^q_goal: contains NaN or inf",
        lambda b, x=bad: fo(b).rollout(Q0, with_value(QG, 1, x)),
    )
    case(
        f"cartesian-q_goal-{tag}",
        r"^q_goal: contains NaN or inf",
        lambda b, x=bad: fc(b).rollout(Y0, G, Q0, with_value(QG, 1, x)),
    )
    case(
        f"workbench-normal-{tag}",
        r"^rotation\.normal: contains NaN or inf",
        lambda b, x=bad: fp(b).rollout(Y0, G, rotation=dmpkit.Workbench([0.0, x, 1.0])),
    )
    case(
        f"planar-exec-normal-{tag}",
        r"^rotation\.exec_normal: contains NaN or inf",
        lambda b, x=bad: fp(b).rollout(Y0, G, rotation=dmpkit.Planar([x, 0.0, 1.0])),
    )
    case(
        f"planar-demo-normal-{tag}",
        r"^rotation\.demo_normal: contains NaN or inf",
        lambda b, x=bad: fp(b).rollout(Y0, G, rotation=dmpkit.Planar([0, 0, 1.0], [0, 0, x])),
    )
    case(
        f"custom-matrix-{tag}",
        r"^rotation: a custom R_g must be finite",
        lambda b, x=bad: fp(b).rollout(Y0, G, rotation=with_value(np.eye(3), (1, 2), x)),
    )
    case(
        f"cartesian-orientation-rotation-{tag}",
        r"^rotation\[1\]\.normal: contains NaN or inf",
        lambda b, x=bad: fc(b).rollout(
            Y0, G, Q0, QG, rotation=("free", dmpkit.Workbench([x, 0.0, 1.0]))
        ),
    )
    case(
        f"scaling_rotation-dir-{tag}",
        r"^new_dir: contains NaN or inf",
        lambda b, x=bad: dmpkit.scaling_rotation([1.0, 0, 0], [0, x, 1.0], backend=b),
    )
    case(
        f"batch-starts-{tag}",
        r"^starts: contains NaN or inf",
        lambda b, x=bad: fp(b).rollout_batch(with_value(np.zeros((2, 3)), (1, 1), x), [G, G]),
    )

case(
    "none-in-start-is-nan", r"^start: contains NaN or inf", lambda b: fp(b).rollout([None, 0, 0], G)
)

# -- shapes ------------------------------------------------------------------------------------
case("y-(T,2)", r"^y: expected shape \(T, 3\), got \(301, 2\)", lambda b: P(b).fit(T, Y[:, :2]))
case("y-(3,)", r"^y: expected shape \(T, 3\), got \(3,\)", lambda b: P(b).fit(T, Y[0]))
case("y-(T,)", r"^y: expected shape \(T, 3\), got \(301,\)", lambda b: P(b).fit(T, T))
case("q-(T,3)", r"^q: expected shape \(T, 4\), got \(301, 3\)", lambda b: O(b).fit(T, Q[:, :3]))
case("q-(4,)", r"^q: expected shape \(T, 4\), got \(4,\)", lambda b: O(b).fit(T, Q0))
case("cartesian-q-(T,3)", r"^q: expected shape \(T, 4\)", lambda b: C(b).fit(T, Y, Q[:, 1:]))
case("t-2d", r"^t: expected shape \(T,\), got \(301, 1\)", lambda b: P(b).fit(T[:, None], Y))
case("y_dot-(T,2)", r"^y_dot: expected shape \(T, 3\)", lambda b: P(b).fit(T, Y, Y[:, :2]))
case(
    "start-2-elements",
    r"^start: expected shape \(3,\), got \(2,\)",
    lambda b: fp(b).rollout([0.0, 1.0], G),
)
case(
    "goal-4-elements", r"^goal: expected shape \(3,\), got \(4,\)", lambda b: fp(b).rollout(Y0, QG)
)
case(
    "q_start-3-elements",
    r"^q_start: expected shape \(4,\), got \(3,\)",
    lambda b: fo(b).rollout(Q0[:3], QG),
)
case(
    "cartesian-start-2-elements",
    r"^start: expected shape \(3,\)",
    lambda b: fc(b).rollout(Y0[:2], G, Q0, QG),
)
case(
    "custom-matrix-(4,4)",
    r"^rotation: expected 'free', Workbench, Planar or a \(3, 3\) rotation matrix",
    lambda b: fp(b).rollout(Y0, G, rotation=np.eye(4)),
)
case(
    "workbench-normal-(2,)",
    r"^rotation\.normal: expected shape \(3,\)",
    lambda b: fp(b).rollout(Y0, G, rotation=dmpkit.Workbench([0.0, 1.0])),
)
case(
    "batch-starts-(B,2)",
    r"^starts: expected shape \(T, 3\)",
    lambda b: fp(b).rollout_batch(np.zeros((2, 2)), np.zeros((2, 2))),
)
case(
    "to_scalar_last-(3,)",
    r"^q: expected shape \(\.\.\., 4\)",
    lambda b: dmpkit.to_scalar_last([1.0, 0, 0]),
)
case(
    "to_scalar_first-(2,3)",
    r"^q: expected shape \(\.\.\., 4\)",
    lambda b: dmpkit.to_scalar_first(np.zeros((2, 3))),
)

# -- dtypes ------------------------------------------------------------------------------------
_OBJ = np.array([object()] * 3, dtype=object)
case(
    "t-strings",
    r"^t: cannot be converted to a float64 array",
    lambda b: P(b).fit(np.array(["a"] * len(T)), Y),
)
case(
    "y-strings",
    r"^y: cannot be converted to a float64 array",
    lambda b: P(b).fit(T, [["a", "b", "c"]] * len(T)),
)
case(
    "y-objects",
    r"^y: cannot be converted to a float64 array",
    lambda b: P(b).fit(T, np.array([[object()] * 3] * len(T), dtype=object)),
)
case(
    "q-objects",
    r"^q: cannot be converted to a float64 array",
    lambda b: O(b).fit(T, np.array([[object()] * 4] * len(T), dtype=object)),
)
case(
    "start-string",
    r"^start: cannot be converted to a float64 array",
    lambda b: fp(b).rollout("abc", G),
)
case("goal-objects", r"^goal: cannot be converted", lambda b: fp(b).rollout(Y0, _OBJ))
case(
    "q_goal-string",
    r"^q_goal: cannot be converted",
    lambda b: fo(b).rollout(Q0, ["w", "x", "y", "z"]),
)
_ROTATION_ASARRAY_BUG = (
    "python/dmpkit/rotation.py:78 rotation_arg calls np.asarray(rotation, float64) unguarded: "
    "a non-numeric rotation raises a bare ValueError/TypeError instead of DMPError"
)
case(
    "custom-matrix-strings",
    r"^rotation",
    lambda b: fp(b).rollout(Y0, G, rotation=np.array([["a"] * 3] * 3)),
)
case(
    "rotation-object",
    r"^rotation",
    lambda b: fp(b).rollout(Y0, G, rotation=object()),
)
case(
    "rotation-dict",
    r"^rotation",
    lambda b: fp(b).rollout(Y0, G, rotation={"kind": "free"}),
)
case("dt-string", r"^dt: expected a real number, got str", lambda b: fp(b).rollout(Y0, G, "0.1"))
case("dt-bool", r"^dt: expected a real number, got bool", lambda b: fp(b).rollout(Y0, G, True))
case("tau-list", r"^tau: expected a real number", lambda b: fp(b).rollout(Y0, G, tau=[1.0]))
case("alpha_z-string", r"^alpha_z: expected a real number", lambda b: P(b, alpha_z="80"))

# -- sample count, time stamps, lengths -------------------------------------------------------
case("2-samples", r"^t: a demonstration needs at least 3 samples", lambda b: P(b).fit(T[:2], Y[:2]))
case("0-samples", r"^t: a demonstration needs at least 3 samples", lambda b: P(b).fit([], Y[:0]))
case(
    "orientation-2-samples",
    r"^t: a demonstration needs at least 3 samples",
    lambda b: O(b).fit(T[:2], Q[:2]),
)
case(
    "t-duplicate",
    r"^t: time stamps must be strictly increasing, but t\[10\]",
    lambda b: P(b).fit(with_value(T, 10, T[9]), Y),
)
case(
    "t-decreasing",
    r"^t: time stamps must be strictly increasing",
    lambda b: P(b).fit(T[::-1], Y),
)
case(
    "orientation-t-decreasing",
    r"^t: time stamps must be strictly increasing",
    lambda b: O(b).fit(with_value(T, 100, 0.0), Q),
)
case("y-length", r"^y: expected 301 rows", lambda b: P(b).fit(T, Y[:-1]))
case("q-length", r"^q: expected 301 rows", lambda b: O(b).fit(T, Q[:-1]))
case("cartesian-q-length", r"^q: expected 301 rows", lambda b: C(b).fit(T, Y, Q[1:]))
case("y_ddot-length", r"^y_ddot: expected 301 rows", lambda b: P(b).fit(T, Y, None, Y[1:]))

# -- zero-norm quaternions ----------------------------------------------------------------------
case(
    "q-zero-row",
    r"^q: quaternion norm 0 < 1e-06 \(row 5\)",
    lambda b: O(b).fit(T, with_value(Q, 5, 0.0)),
)
case("q-tiny-row", r"^q: quaternion norm", lambda b: O(b).fit(T, with_value(Q, 0, 1e-9 * Q[0])))
case(
    "cartesian-q-zero-row", r"^q: quaternion norm", lambda b: C(b).fit(T, Y, with_value(Q, 9, 0.0))
)
case("q_start-zero", r"^q_start: quaternion norm 0", lambda b: fo(b).rollout(np.zeros(4), QG))
case("q_goal-zero", r"^q_goal: quaternion norm", lambda b: fo(b).rollout(Q0, [0, 0, 0, 1e-9]))
case("runner-q_goal-zero", r"^q_goal: quaternion norm", lambda b: fo(b).start(Q0, np.zeros(4)))
case(
    "cartesian-q_start-zero",
    r"^q_start: quaternion norm",
    lambda b: fc(b).rollout(Y0, G, np.zeros(4), QG),
)
case(
    "batch-q_goals-zero",
    r"^q_goals: quaternion norm",
    lambda b: fo(b).rollout_batch([Q0, Q0], [QG, np.zeros(4)]),
)

# -- formulation refusals (math.md §6, 7)
# ------------------------------------------------------------
case(
    "original-demo-coordinate-equal",
    r"(?s)'original'.*coordinate y \(index 1\).*formulation='global'",
    lambda b: P(b, formulation="original").fit(T, with_value(Y, (-1, 1), Y[0, 1])),
)
case(
    "original-orientation-demo-coordinate-equal",
    r"(?s)'original'.*coordinate z \(index 2\).*formulation='global'",
    lambda b: O(b, formulation="original").fit(T, ORI_ZERO_Z),
)
case(
    "original-cartesian-demo-coordinate-equal",
    r"(?s)'original'.*coordinate x \(index 0\).*formulation='global'",
    lambda b: C(b, formulation="original").fit(T, with_value(Y, (-1, 0), Y[0, 0]), Q),
)
case(
    "global-demo-ends-at-start",
    r"(?s)'global' cannot encode.*(ends where it starts|goal equals its start)",
    lambda b: P(b).fit(T, with_value(Y, -1, Y[0])),
)
case(
    "global-orientation-demo-ends-at-start",
    r"(?s)'global' cannot encode.*(ends where it starts|final orientation equals its initial)",
    lambda b: O(b).fit(T, with_value(Q, -1, Q[0])),
)
_SAME = r"(?s)'global' cannot execute.*(goal equals the new start|goal == (q_)?start)"
case("global-goal-equals-start", _SAME, lambda b: fp(b).rollout(Y0, Y0))
case("global-goal-equals-start-runner", _SAME, lambda b: fp(b).start(G, G))
case("global-goal-equals-start-batch", _SAME, lambda b: fp(b).rollout_batch([Y0, Y0], [G, Y0]))
case("global-q_goal-equals-q_start", _SAME, lambda b: fo(b).rollout(Q0, Q0))
case("global-q_goal-equals-minus-q_start", _SAME, lambda b: fo(b).rollout(Q0, -2 * Q0))
case("global-q_goal-equals-q_start-runner", _SAME, lambda b: fo(b).start(QG, QG))
case("global-cartesian-q_goal-equals-q_start", _SAME, lambda b: fc(b).rollout(Y0, G, Q0, Q0))
case("global-cartesian-goal-equals-start", _SAME, lambda b: fc(b).rollout(G, G, Q0, QG))

# -- rotation refusals (math.md §5)
# -------------------------------------------------------------------
case(
    "planar-normal-parallel-to-motion",
    r"execution plane normal.*parallel",
    lambda b: fp(b).rollout(Y0, G, rotation=dmpkit.Planar(3.0 * (G - Y0))),
)
case(
    "planar-demo-normal-parallel-to-demo-motion",
    r"demonstration plane normal.*parallel",
    lambda b: fp(b).rollout(Y0, G + [0, 0, 0.3], rotation=dmpkit.Planar([0, 0, 1.0], G - Y0)),
)
case(
    "planar-straight-line-demo-without-demo_normal",
    r"(?s)straight line.*demo_normal",
    lambda b: straight_line_dmp(b).rollout(Y0, G + [0, 0, 0.3], rotation=dmpkit.Planar([0, 0, 1])),
)
case(
    "planar-scaling_rotation-without-demo_normal",
    r"(?s)straight line.*demo_normal",
    lambda b: dmpkit.scaling_rotation([1, 0, 0], [0, 1, 0], dmpkit.Planar([0, 0, 1]), backend=b),
)
case(
    "custom-scaled-identity",
    r"(?s)R.*(proper rotation|orthonormal)",
    lambda b: fp(b).rollout(Y0, G, rotation=2.0 * np.eye(3)),
)
case(
    "custom-reflection",
    r"(?s)proper rotation.*det R = -1",
    lambda b: fp(b).rollout(Y0, G, rotation=np.diag([1.0, 1.0, -1.0])),
)
case(
    "custom-rotation-not-mapping-n_d-to-n",
    r"direction.* to the new",
    lambda b: fp(b).rollout(Y0, G + [0, 0, 1.0], rotation=np.eye(3)),
)
case(
    "custom-scaling_rotation-not-mapping",
    r"direction.* to the new",
    lambda b: dmpkit.scaling_rotation([1, 0, 0], [0, 1, 0], np.eye(3), backend=b),
)
case(
    "workbench-zero-normal",
    r"(?i)workbench normal.*non-zero",
    lambda b: fp(b).rollout(Y0, G, rotation=dmpkit.Workbench([0, 0, 0])),
)
case(
    "scaling_rotation-zero-dir",
    r"^demo_dir: a direction must be non-zero",
    lambda b: dmpkit.scaling_rotation([0, 0, 0], [1, 0, 0], backend=b),
)

# -- execution parameters -----------------------------------------------------------------------
for val in (0.0, -0.01, NAN, INF):
    case(f"dt={val}", r"^dt must be a finite number > 0", lambda b, x=val: fp(b).rollout(Y0, G, x))
    case(
        f"tau={val}",
        r"^tau must be a finite number > 0",
        lambda b, x=val: fp(b).rollout(Y0, G, tau=x),
    )
    case(
        f"duration={val}",
        r"^duration must be a finite number > 0",
        lambda b, x=val: fp(b).rollout(Y0, G, duration=x),
    )
case("runner-tau=0", r"^tau must be", lambda b: fp(b).start(Y0, G, tau=0.0))
case("orientation-dt=-1", r"^dt must be", lambda b: fo(b).rollout(Q0, QG, -1.0))
case(
    "cartesian-duration=0", r"^duration must be", lambda b: fc(b).rollout(Y0, G, Q0, QG, duration=0)
)
case("batch-dt=0", r"^dt must be", lambda b: fp(b).rollout_batch([Y0], [G], 0.0))
case("fit-tau=0", r"^tau must be a finite number > 0", lambda b: P(b).fit(T, Y, tau=0.0))
case("fit-tau=-1", r"^tau must be", lambda b: O(b).fit(T, Q, tau=-1.0))

# -- constructor parameters ------------------------------------------------------------------
for nk in (1, 0, -5, 2.5, "20", True, None):
    case(
        f"n_kernels={nk!r}",
        r"^n_kernels must be an integer in \[2, ",
        lambda b, x=nk: P(b, n_kernels=x),
    )
case("orientation-n_kernels=1", r"^n_kernels", lambda b: O(b, n_kernels=1))
case("cartesian-n_kernels=1.0", r"^n_kernels", lambda b: C(b, n_kernels=1.0))
for name in ("alpha_z", "beta_z", "alpha_x", "kernel_width"):
    for val in (-1.0, 0.0, NAN, INF):
        case(
            f"{name}={val}",
            rf"^{name} must be a finite number > 0",
            lambda b, n=name, x=val: P(b, **{n: x}),
        )
for val in (-1.0, -1e-12, NAN, INF):
    case(f"ridge={val}", r"^ridge must be a finite number >= 0", lambda b, x=val: P(b, ridge=x))
case("orientation-alpha_x=-1", r"^alpha_x must be", lambda b: O(b, alpha_x=-1.0))
case("cartesian-ridge=-1", r"^ridge must be", lambda b: C(b, train="ls", ridge=-1.0))

# -- unknown option strings ------------------------------------------------------------------
_ONE_OF = r"must be one of .*got '{}'"
case(
    "formulation",
    r"^formulation " + _ONE_OF.format("ijspeert"),
    lambda b: P(b, formulation="ijspeert"),
)
case("formulation-case", r"^formulation must be one of", lambda b: O(b, formulation="Global"))
case("train", r"^train " + _ONE_OF.format("gmr"), lambda b: P(b, train="gmr"))
case("train-None", r"^train must be one of", lambda b: C(b, train=None))
case("backend", r"^backend must be", lambda b: dmpkit.PositionDMP(backend="cuda"))
case(
    "backend-scaling_rotation",
    r"^backend must be",
    lambda b: dmpkit.scaling_rotation([1, 0, 0], [0, 1, 0], backend="cuda"),
)
case(
    "integrator",
    r"^integrator " + _ONE_OF.format("rk45"),
    lambda b: fp(b).rollout(Y0, G, integrator="rk45"),
)
case(
    "integrator-runner",
    r"^integrator must be one of",
    lambda b: fo(b).start(Q0, QG, integrator="RK4"),
)
case(
    "branch",
    r"^branch " + _ONE_OF.format("longest"),
    lambda b: fo(b).rollout(Q0, QG, branch="longest"),
)
case(
    "branch-cartesian",
    r"^branch must be one of",
    lambda b: fc(b).rollout(Y0, G, Q0, QG, branch="x"),
)
case("branch-runner", r"^branch must be one of", lambda b: fo(b).start(Q0, QG, branch=""))
case(
    "initial_velocity",
    r"^initial_velocity " + _ONE_OF.format("fast"),
    lambda b: fp(b).rollout(Y0, G, initial_velocity="fast"),
)
case(
    "initial_velocity-batch",
    r"^initial_velocity must be one of",
    lambda b: fo(b).rollout_batch([Q0], [QG], initial_velocity=0),
)
case(
    "rotation",
    r"^rotation: unknown rotation 'workbench'",
    lambda b: fp(b).rollout(Y0, G, rotation="workbench"),
)
case(
    "rotation-runner", r"^rotation: unknown rotation", lambda b: fp(b).start(Y0, G, rotation="none")
)
case(
    "rotation-orientation",
    r"^rotation: unknown rotation",
    lambda b: fo(b).rollout(Q0, QG, rotation="Free"),
)
case(
    "rotation-cartesian-pair",
    r"^rotation\[1\]: unknown rotation 'xx'",
    lambda b: fc(b).rollout(Y0, G, Q0, QG, rotation=("free", "xx")),
)
case(
    "rotation-cartesian-single",
    r"^rotation\[0\]: unknown rotation",
    lambda b: fc(b).rollout(Y0, G, Q0, QG, rotation="planar"),
)
case(
    "rotation-not-a-spec",
    r"^rotation: expected 'free', Workbench, Planar or a \(3, 3\) rotation matrix",
    lambda b: fp(b).rollout(Y0, G, rotation=42),
)
case(
    "rotation-scaling_rotation",
    r"^rotation: unknown rotation",
    lambda b: dmpkit.scaling_rotation([1, 0, 0], [0, 1, 0], "custom", backend=b),
)

# -- use before fit -----------------------------------------------------------------------------
_NF = r"not fitted"
case("rollout-before-fit", _NF, lambda b: P(b).rollout(Y0, G))
case("rollout_batch-before-fit", _NF, lambda b: P(b).rollout_batch([Y0], [G]))
case("start-before-fit", _NF, lambda b: P(b).start(Y0, G))
case("weights-before-fit", _NF, lambda b: P(b).weights)
case("centers-before-fit", _NF, lambda b: P(b).centers)
case("tau_demo-before-fit", _NF, lambda b: P(b).tau_demo)
case("demo_goal-before-fit", _NF, lambda b: P(b).demo_goal)
case("orientation-rollout-before-fit", _NF, lambda b: O(b).rollout(Q0, QG))
case("orientation-start-before-fit", _NF, lambda b: O(b).start(Q0, QG))
case("orientation-weights-before-fit", _NF, lambda b: O(b).weights)
case("orientation-demo_initial_error-before-fit", _NF, lambda b: O(b).demo_initial_error)
case("cartesian-rollout-before-fit", _NF, lambda b: C(b).rollout(Y0, G, Q0, QG))
case("cartesian-start-before-fit", _NF, lambda b: C(b).start(Y0, G, Q0, QG))
case("cartesian-weights-before-fit", _NF, lambda b: C(b).weights)
case("cartesian-orientation_weights-before-fit", _NF, lambda b: C(b).orientation_weights)


def _failed_fit_then_rollout(b):
    d = P(b, formulation="original")
    with pytest.raises(dmpkit.DMPError):
        d.fit(T, with_value(Y, (-1, 1), Y[0, 1]))
    d.rollout(Y0, G)


case("rollout-after-failed-fit", _NF, _failed_fit_then_rollout)


# -- runners ---------------------------------------------------------------------------------
def _runners(b):
    return {
        "position": (fp(b).start(Y0, G), 10, np.array([NAN, 0.0, 0.0])),
        "orientation": (fo(b).start(Q0, QG), 11, np.array([NAN, 0.0, 0.0, 1.0])),
        "cartesian": (fc(b).start(Y0, G, Q0, QG), 20, None),
    }


for kind in ("position", "orientation", "cartesian"):
    for val in (0.0, -1.0, NAN, INF):
        case(
            f"{kind}-runner-step({val})",
            r"^dt must be",
            lambda b, k=kind, x=val: _runners(b)[k][0].step(x),
        )
        case(
            f"{kind}-runner-step_into({val})",
            r"^dt must be",
            lambda b, k=kind, x=val: _runners(b)[k][0].step_into(x, np.zeros(_runners(b)[k][1])),
        )
    for delta in (-1, 1):
        case(
            f"{kind}-runner-step_into-size{delta:+d}",
            r"^out.*\({}\,\)".format({"position": 10, "orientation": 11, "cartesian": 20}[kind]),
            lambda b, k=kind, d=delta: _runners(b)[k][0].step_into(
                0.01, np.zeros(_runners(b)[k][1] + d)
            ),
        )
case(
    "position-runner-set_goal-nan",
    r"^goal.*finite",
    lambda b: fp(b).start(Y0, G).set_goal(np.array([NAN, 0.0, 0.0])),
)
case(
    "position-runner-set_goal-inf",
    r"^goal.*finite",
    lambda b: fp(b).start(Y0, G).set_goal(np.array([0.0, INF, 0.0])),
)
case(
    "position-runner-set_goal-shape",
    r"^goal.*shape.*3",
    lambda b: fp(b).start(Y0, G).set_goal(np.zeros(2)),
)
case(
    "position-runner-set_goal-to-start",
    _SAME,
    lambda b: fp(b).start(Y0, G).set_goal(Y0.copy()),
)
case(
    "orientation-runner-set_goal-nan",
    r"^q_goal.*finite",
    lambda b: fo(b).start(Q0, QG).set_goal(np.array([NAN, 0.0, 0.0, 1.0])),
)
case(
    "orientation-runner-set_goal-zero",
    r"^q_goal.*norm",
    lambda b: fo(b).start(Q0, QG).set_goal(np.zeros(4)),
)
case(
    "orientation-runner-set_goal-to-start",
    _SAME,
    lambda b: fo(b).start(Q0, QG).set_goal(Q0.copy()),
)
case(
    "cartesian-runner-set_goal-nan",
    r"^goal.*finite",
    lambda b: fc(b).start(Y0, G, Q0, QG).set_goal(np.array([NAN, 0.0, 0.0]), QG),
)
case(
    "cartesian-runner-set_goal-q-nan",
    r"^q_goal.*finite",
    lambda b: fc(b).start(Y0, G, Q0, QG).set_goal(G, np.array([1.0, NAN, 0.0, 0.0])),
)

# -- batches ---------------------------------------------------------------------------------
case(
    "batch-mismatched-counts",
    r"^goals: 3 goals for 2 starts",
    lambda b: fp(b).rollout_batch(np.zeros((2, 3)), np.ones((3, 3))),
)
case(
    "orientation-batch-mismatched-counts",
    r"^q_goals: 3 goals for 2 starts",
    lambda b: fo(b).rollout_batch(np.tile(Q0, (2, 1)), np.tile(QG, (3, 1))),
)
case(
    "batch-single-vector",
    r"^starts, goals: a batch needs \(B, \.\.\.\) arrays with one row per item, or weights",
    lambda b: fp(b).rollout_batch(Y0, G),
)


# ==============================================================================================
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("call, regex", CASES)
def test_bad_input_raises_dmperror(call, regex, backend):
    with pytest.raises(dmpkit.DMPError, match=regex) as info:
        call(backend)
    assert isinstance(info.value, ValueError)
    assert str(info.value), "the message must not be empty"


@pytest.mark.parametrize("backend", BACKENDS)
def test_nothing_but_dmperror_escapes(backend):
    """Sweep every case: the only exception type that may come out is DMPError; a Rust panic
    (pyo3_runtime.PanicException, a BaseException) is a bug."""
    offenders = []
    for p in CASES:
        if p.marks:  # known bugs, reported by their own xfail case
            continue
        call = p.values[0]
        try:
            call(backend)
        except dmpkit.DMPError:
            continue
        except BaseException as exc:  # noqa: B036 - PanicException derives from BaseException
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            offenders.append(f"{p.id}: {type(exc).__module__}.{type(exc).__name__}: {exc}")
        else:
            offenders.append(f"{p.id}: no exception")
    assert not offenders, "\n".join(offenders)


def test_dmperror_is_one_family():
    assert issubclass(dmpkit.DMPError, ValueError)
    assert dmpkit.DMPError is dmpkit._errors.DMPError
    assert issubclass(dmpkit.DMPWarning, UserWarning)


# -- accepted inputs that look suspicious --------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_sign_flipped_quaternion_demo_gives_the_same_rollout(backend):
    flipped = Q.copy()
    flipped[1::2] *= -1.0
    clean = fo(backend)
    dirty = O(backend).fit(T, flipped)
    np.testing.assert_allclose(dirty.weights, clean.weights, rtol=0, atol=SIGN_FLIP_TOL)
    a = clean.rollout(Q0, QG, 0.01)
    c = dirty.rollout(Q0, QG, 0.01)
    for name in ("quat", "omega", "omega_dot", "error", "phase"):
        np.testing.assert_allclose(getattr(c, name), getattr(a, name), rtol=0, atol=SIGN_FLIP_TOL)


@pytest.mark.parametrize("backend", BACKENDS)
def test_unnormalised_quaternions_are_accepted(backend):
    a = fo(backend).rollout(Q0, QG, 0.01)
    c = O(backend).fit(T, 3.0 * Q).rollout(0.5 * Q0, 7.0 * QG, 0.01)
    np.testing.assert_allclose(c.quat, a.quat, rtol=0, atol=SIGN_FLIP_TOL)


def _demo_with_z_ratio(ratio):
    """The demo with g_d,z - y0_d,z = ratio·||g_d - y0_d|| exactly (the norm includes Δ_z)."""
    dxy = np.linalg.norm((G - Y0)[:2])
    return with_value(Y, (-1, 2), Y[0, 2] + ratio * dxy / np.sqrt(1.0 - ratio**2))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("ratio", [2e-6, 1e-3, 0.0099])
def test_original_warns_for_a_nearly_equal_coordinate(backend, ratio):
    with pytest.warns(dmpkit.DMPWarning, match=r"(?s)'original'.*coordinate z \(index 2\)"):
        m = P(backend, formulation="original").fit(T, _demo_with_z_ratio(ratio))
    assert m.fitted


@pytest.mark.parametrize("backend", BACKENDS)
def test_original_refuses_below_the_refusal_threshold(backend):
    with pytest.raises(dmpkit.DMPError, match=r"coordinate z"):
        P(backend, formulation="original").fit(T, _demo_with_z_ratio(5e-7))


@pytest.mark.parametrize("backend", BACKENDS)
def test_original_does_not_warn_just_above_the_warning_threshold(backend):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        P(backend, formulation="original").fit(T, _demo_with_z_ratio(0.0101))


@pytest.mark.parametrize("backend", BACKENDS)
def test_no_warning_for_well_separated_coordinates(backend):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        P(backend, formulation="original").fit(T, Y)
        O(backend, formulation="original").fit(T, Q)


@pytest.mark.parametrize("backend", BACKENDS)
def test_original_executes_with_a_shared_start_goal_coordinate(backend):
    """math.md §7: `original` with g_j = y0_j is allowed (that coordinate's forcing is zero)."""
    m = fitted("position", backend, formulation="original")
    goal = with_value(G, 1, Y0[1])
    tr = m.rollout(Y0, goal, 0.01)
    assert np.all(np.isfinite(tr.pos))
    np.testing.assert_allclose(tr.pos[:, 1], Y0[1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_bio_executes_with_goal_equal_to_start(backend):
    tr = fitted("position", backend, formulation="bio").rollout(Y0, Y0, 0.01, duration=4.8)
    assert np.all(np.isfinite(tr.pos))
    # the forcing term moves it away and back: it ends where it started (the goal)
    assert np.abs(tr.pos - Y0).max() > 1e-3
    assert np.linalg.norm(tr.pos[-1] - Y0) < 1e-4


# -- robustness found while probing, beyond the listed refusals --------------------------------
@pytest.mark.parametrize(
    "backend",
    [
        "rust",
        "numpy",
    ],
)
def test_absurdly_long_rollout_is_refused(backend):
    with pytest.raises(dmpkit.DMPError, match=r"^dt"):
        fp(backend).rollout(Y0, G, dt=1e-12)


@pytest.mark.parametrize(
    "backend",
    [
        "rust",
        "numpy",
    ],
)
def test_overflowing_demo_is_refused(backend):
    with np.errstate(all="ignore"), pytest.raises(dmpkit.DMPError):
        P(backend).fit(T * 1e300, Y)


@pytest.mark.parametrize("backend", BACKENDS)
def test_runner_set_goal_accepts_array_like(backend):
    run = fp(backend).start(Y0, G)
    run.step(0.01)
    run.set_goal([0.7, 0.5, 0.0])
    assert np.array_equal(run.goal, [0.7, 0.5, 0.0])
    run.step(0.01)
    assert np.all(np.isfinite(run.pos))
    for _ in range(600):  # 6 s: the motion settles at the new goal
        run.step(0.01)
    assert np.linalg.norm(run.pos - [0.7, 0.5, 0.0]) < 1e-4


@pytest.mark.parametrize(
    "backend",
    [
        "rust",
        "numpy",
    ],
)
def test_runner_wrong_buffer_types_raise_dmperror(backend):
    run = fp(backend).start(Y0, G)
    with pytest.raises(dmpkit.DMPError, match=r"^out"):
        run.step_into(0.01, np.zeros(10, dtype=np.int64))
    ro = np.zeros(10)
    ro.flags.writeable = False
    with pytest.raises(dmpkit.DMPError, match=r"^out"):
        run.step_into(0.01, ro)
    with pytest.raises(dmpkit.DMPError, match=r"^out"):
        run.step_into(0.01, np.zeros((1, 10)))
    with pytest.raises(dmpkit.DMPError, match=r"^out"):
        run.step_into(0.01, [0.0] * 10)
    with pytest.raises(dmpkit.DMPError, match=r"^dt"):
        run.step("a")


# -- the compiled engines, called directly ----------------------------------------------------
FREE = ("free", None, None, None)
_PARAMS = params(20, 80.0, 20.0, 4.61, "global", "lwr", 0.0, 1.0)


def _pe():
    e = _core.PositionEngine(_PARAMS)
    e.fit(T, Y)
    return e


def _oe():
    e = _core.OrientationEngine(_PARAMS)
    e.fit(T, Q)
    return e


def _ce():
    e = _core.CartesianEngine(_PARAMS)
    e.fit(T, Y, Q)
    return e


def _params(**kw):
    """``_PARAMS`` with some values replaced."""
    return {**_PARAMS, **kw}


def _roll(e, rot=FREE, dt=0.01, tau=None, dur=None, integ="euler", iv="zero", s=Y0, g=G):
    o = raw_opts(dt=dt, tau=tau, duration=dur, rotation=rot, integrator=integ, initial_velocity=iv)
    return e.rollout(np.asarray(s, float), np.asarray(g, float), o)


def _oroll(e, rot=FREE, dt=0.01, integ="euler", iv="zero", br="demo", s=Q0, g=QG):
    o = raw_opts(dt=dt, rotation=rot, integrator=integ, initial_velocity=iv, branch=br)
    return e.rollout(np.asarray(s, float), np.asarray(g, float), o)


RAW_DMPERROR = [
    ("n_kernels-negative", r"n_kernels", lambda: _core.PositionEngine(_params(n_kernels=-3))),
    ("n_kernels-1", r"n_kernels", lambda: _core.OrientationEngine(_params(n_kernels=1))),
    ("n_kernels-huge", r"n_kernels", lambda: _core.CartesianEngine(_params(n_kernels=10**7))),
    ("alpha_z-negative", r"alpha_z", lambda: _core.PositionEngine(_params(alpha_z=-80.0))),
    ("beta_z-nan", r"beta_z", lambda: _core.PositionEngine(_params(beta_z=NAN))),
    ("alpha_x-zero", r"alpha_x", lambda: _core.PositionEngine(_params(alpha_x=0.0))),
    ("ridge-negative", r"ridge", lambda: _core.PositionEngine(_params(ridge=-1.0))),
    ("kernel_width-zero", r"kernel_width", lambda: _core.PositionEngine(_params(kernel_width=0.0))),
    ("formulation", r"formulation", lambda: _core.PositionEngine(_params(formulation="glob"))),
    ("train", r"train", lambda: _core.OrientationEngine(_params(train="x"))),
    ("fit-2-samples", r"at least 3", lambda: _core.PositionEngine(_PARAMS).fit(T[:2], Y[:2])),
    ("fit-length", r"^y: expected 301", lambda: _core.PositionEngine(_PARAMS).fit(T, Y[:-1])),
    ("fit-y-(T,2)", r"^y: expected shape", lambda: _core.PositionEngine(_PARAMS).fit(T, Y[:, :2])),
    ("fit-t-nan", r"^t:", lambda: _core.PositionEngine(_PARAMS).fit(with_value(T, 3, NAN), Y)),
    ("fit-t-decreasing", r"increasing", lambda: _core.PositionEngine(_PARAMS).fit(T[::-1], Y)),
    ("fit-y-inf", r"^y:", lambda: _core.PositionEngine(_PARAMS).fit(T, with_value(Y, 2, INF))),
    (
        "fit-tau_demo",
        r"tau_demo",
        lambda: _core.PositionEngine(_PARAMS).fit(T, Y, None, None, -1.0),
    ),
    (
        "fit-y_dot-length",
        r"^y_dot",
        lambda: _core.PositionEngine(_PARAMS).fit(T, Y, np.zeros((5, 3))),
    ),
    ("ofit-zero-q", r"norm", lambda: _core.OrientationEngine(_PARAMS).fit(T, with_value(Q, 4, 0))),
    (
        "ofit-nan-q",
        r"finite",
        lambda: _core.OrientationEngine(_PARAMS).fit(T, with_value(Q, 4, NAN)),
    ),
    ("ofit-q-(T,3)", r"^q:", lambda: _core.OrientationEngine(_PARAMS).fit(T, Q[:, :3].copy())),
    ("cfit-q-length", r"^q:", lambda: _core.CartesianEngine(_PARAMS).fit(T, Y, Q[:-3].copy())),
    ("not-fitted", r"not fitted", lambda: _roll(_core.PositionEngine(_PARAMS))),
    ("not-fitted-weights", r"not fitted", lambda: _core.OrientationEngine(_PARAMS).weights),
    ("start-(2,)", r"^start: expected shape", lambda: _roll(_pe(), s=[0.0, 0.0])),
    ("start-nan", r"^start:.*finite", lambda: _roll(_pe(), s=[NAN, 0, 0])),
    ("goal-inf", r"^goal:.*finite", lambda: _roll(_pe(), g=[INF, 0, 0])),
    ("dt-zero", r"^dt", lambda: _roll(_pe(), dt=0.0)),
    ("dt-nan", r"^dt", lambda: _roll(_pe(), dt=NAN)),
    ("dt-huge-K", r"^dt", lambda: _roll(_pe(), dt=1e-12)),
    ("tau-negative", r"^tau", lambda: _roll(_pe(), tau=-1.0)),
    ("duration-zero", r"^duration", lambda: _roll(_pe(), dur=0.0)),
    ("integrator", r"integrator", lambda: _roll(_pe(), integ="rk5")),
    ("initial_velocity", r"initial_velocity", lambda: _roll(_pe(), iv="fast")),
    ("rotation-kind", r"^rotation: unknown kind", lambda: _roll(_pe(), ("spin", None, None, None))),
    ("rotation-kind-empty", r"^rotation", lambda: _roll(_pe(), ("", None, None, None))),
    ("workbench-none", r"^rotation", lambda: _roll(_pe(), ("workbench", None, None, None))),
    (
        "workbench-nan",
        r"finite",
        lambda: _roll(_pe(), ("workbench", np.array([NAN, 0, 1.0]), None, None)),
    ),
    (
        "workbench-(2,)",
        r"shape \(3,\)",
        lambda: _roll(_pe(), ("workbench", np.zeros(2), None, None)),
    ),
    ("planar-none", r"^rotation", lambda: _roll(_pe(), ("planar", None, None, None))),
    (
        "planar-demo-nan",
        r"demo_normal",
        lambda: _roll(_pe(), ("planar", np.array([0, 0, 1.0]), np.array([NAN, 0, 1.0]), None)),
    ),
    ("custom-none", r"^rotation", lambda: _roll(_pe(), ("custom", None, None, None))),
    ("custom-(2,2)", r"\(3, 3\)", lambda: _roll(_pe(), ("custom", None, None, np.eye(2)))),
    (
        "custom-nan",
        r"finite",
        lambda: _roll(_pe(), ("custom", None, None, np.full((3, 3), NAN))),
    ),
    (
        "custom-not-rotation",
        r"proper rotation",
        lambda: _roll(_pe(), ("custom", None, None, 2 * np.eye(3))),
    ),
    (
        "batch-mismatch",
        r"goals",
        lambda: _pe().rollout_batch(np.zeros((2, 3)), np.ones((3, 3)), raw_opts(dt=0.01)),
    ),
    (
        "batch-nan",
        r"finite",
        lambda: _pe().rollout_batch(np.full((2, 3), NAN), np.ones((2, 3)), raw_opts(dt=0.01)),
    ),
    (
        "batch-(B,2)",
        r"^starts",
        lambda: _pe().rollout_batch(np.zeros((2, 2)), np.ones((2, 2)), raw_opts(dt=0.01)),
    ),
    ("start-iv", r"initial_velocity", lambda: _pe().start(Y0, G, raw_opts(initial_velocity="x"))),
    (
        "start-nan",
        r"finite",
        lambda: _pe().start(with_value(Y0, 0, NAN), G, raw_opts()),
    ),
    (
        "runner-step-negative",
        r"^dt",
        lambda: _pe().start(Y0, G, raw_opts()).step(-1),
    ),
    (
        "runner-step_into-size",
        r"^out",
        lambda: _pe().start(Y0, G, raw_opts()).step_into(0.01, np.zeros(3)),
    ),
    (
        "runner-set_goal-inf",
        r"^goal",
        lambda: _pe().start(Y0, G, raw_opts()).set_goal(np.array([INF, 0, 0])),
    ),
    ("ori-branch", r"branch", lambda: _oroll(_oe(), br="longest")),
    ("ori-q_start-(3,)", r"^q_start", lambda: _oroll(_oe(), s=Q0[:3])),
    ("ori-q_start-inf", r"^q_start", lambda: _oroll(_oe(), s=[INF, 0, 0, 0])),
    ("ori-q_goal-zero", r"^q_goal", lambda: _oroll(_oe(), g=np.zeros(4))),
    ("ori-rotation-kind", r"^rotation", lambda: _oroll(_oe(), ("bad", None, None, None))),
    (
        "ori-batch-zero",
        r"norm",
        lambda: _oe().rollout_batch(np.zeros((2, 4)), np.tile(QG, (2, 1)), raw_opts(dt=0.01)),
    ),
    (
        "ori-runner-set_goal-zero",
        r"^q_goal",
        lambda: _oe().start(Q0, QG, raw_opts()).set_goal(np.zeros(4)),
    ),
    (
        "cart-rotation-kind",
        r"^rotation",
        lambda: _ce().rollout(
            Y0, G, Q0, QG, raw_opts(dt=0.01, orientation_rotation=("x", None, None, None))
        ),
    ),
    (
        "cart-runner-step_into-size",
        r"^out",
        lambda: _ce().start(Y0, G, Q0, QG, raw_opts()).step_into(0.01, np.zeros(11)),
    ),
    (
        "scaling_rotation-kind",
        r"^rotation",
        lambda: _core.scaling_rotation(
            np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), ("bad", None, None, None)
        ),
    ),
    (
        "scaling_rotation-(2,)",
        r"shape",
        lambda: _core.scaling_rotation(np.array([1.0, 0]), np.array([0, 1.0, 0]), FREE),
    ),
]

# Wrong Python types: pyo3's argument extraction raises TypeError (ValueError for a tuple of the
# wrong length, OverflowError for an int that does not fit i64). Acceptable for the raw engine.
RAW_TYPE = [
    ("n_kernels-str", lambda: _core.PositionEngine(_params(n_kernels="a"))),
    ("n_kernels-2**70", lambda: _core.PositionEngine(_params(n_kernels=2**70))),
    ("formulation-int", lambda: _core.PositionEngine(_params(formulation=1))),
    ("fit-list", lambda: _core.PositionEngine(_PARAMS).fit(list(T), Y)),
    ("fit-1d-y", lambda: _core.PositionEngine(_PARAMS).fit(T, T)),
    ("fit-int-y", lambda: _core.PositionEngine(_PARAMS).fit(T, Y.astype(np.int64))),
    ("rotation-3-tuple", lambda: _roll(_pe(), ("free", None, None))),
    ("rotation-str", lambda: _roll(_pe(), "free")),
    ("rotation-vector-list", lambda: _roll(_pe(), ("workbench", [0.0, 0, 1], None, None))),
    ("dt-str", lambda: _roll(_pe(), dt="0.1")),
    ("start-list-of-str", lambda: _pe().start(["a"], G, raw_opts())),
]


@pytest.mark.parametrize("regex, call", [pytest.param(r, c, id=i) for i, r, c in RAW_DMPERROR])
def test_raw_engine_raises_dmperror(regex, call):
    try:
        call()
    except dmpkit.DMPError as exc:
        assert isinstance(exc, ValueError)
        assert re.search(regex, str(exc)), str(exc)
    except BaseException as exc:  # noqa: B036 - catch PanicException
        pytest.fail(f"{type(exc).__module__}.{type(exc).__name__}: {exc}")
    else:
        pytest.fail("no exception")


@pytest.mark.parametrize("call", [pytest.param(c, id=i) for i, c in RAW_TYPE])
def test_raw_engine_wrong_python_types_do_not_panic(call):
    try:
        call()
    except (dmpkit.DMPError, TypeError, ValueError, OverflowError) as exc:
        assert type(exc).__name__ != "PanicException"
    except BaseException as exc:  # noqa: B036
        pytest.fail(f"{type(exc).__module__}.{type(exc).__name__}: {exc}")
    else:
        pytest.fail("no exception")


@pytest.mark.parametrize(
    "n_d, n, plane",
    [
        pytest.param([NAN, 0.0, 0.0], [1.0, 0, 0], None, id="nan-n_d"),
        pytest.param([0.0, 0.0, 0.0], [1.0, 0, 0], None, id="zero-n_d"),
        pytest.param([1.0, 0.0, 0.0], [0, 1.0, 0], [NAN, 0, 0], id="nan-demo-plane-normal"),
    ],
)
def test_raw_scaling_rotation_refuses_non_finite_directions(n_d, n, plane):
    rot = ("planar", np.array([0, 0, 1.0]), None, None) if plane is not None else FREE
    p = None if plane is None else np.asarray(plane, float)
    with pytest.raises(dmpkit.DMPError):
        _core.scaling_rotation(np.asarray(n_d, float), np.asarray(n, float), rot, p)


def test_raw_engine_errors_are_the_python_class():
    with pytest.raises(dmpkit.DMPError) as info:
        _core.PositionEngine(_params(formulation="nope"))
    assert type(info.value) is dmpkit.DMPError
