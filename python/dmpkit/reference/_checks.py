"""Small argument checks shared by the reference engines.

The public classes validate shapes before calling an engine; the reference checks again so it
can be used (and tested) on its own. Every refusal is a :class:`dmpkit._errors.DMPError` whose
message names the argument.
"""

from __future__ import annotations

import cmath
import math
import numbers

import numpy as np

from dmpkit._constants import (
    BRANCHES,
    FORMULATIONS,
    INITIAL_VELOCITIES,
    INTEGRATORS,
    MAX_ROLLOUT_SAMPLES,
    MIN_STEP_REL,
    ORIENTATION_ERROR_MAX,
    QUAT_MIN_NORM,
    TRAIN_METHODS,
)
from dmpkit._errors import DMPError
from dmpkit._validate import as_array as as_float_array
from dmpkit._validate import show
from dmpkit.limits import check_bytes

#: Every eigenvalue ``μ`` with ``|hμ|`` beyond this is outside the Euler and RK4 stability regions.
STABILITY_RADIUS = 4.0

__all__ = [
    "as_array",
    "as_quaternion",
    "as_quaternions",
    "choice",
    "finite_output",
    "fit_memory",
    "output_memory",
    "positive",
    "scaled_norm",
    "times",
    "stable_step",
    "time_grid_size",
]


def positive(name: str, value, allow_zero: bool = False) -> float:
    """Return ``value`` as a float after checking it is finite and > 0 (>= 0 with allow_zero)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise DMPError(f"{name} must be a real number, got {show(value)}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond float64's range
        raise DMPError(f"{name} must be finite, got {show(value)}") from None
    if not math.isfinite(v):
        raise DMPError(f"{name} must be finite, got {v!r}")
    if allow_zero:
        if v < 0.0:
            raise DMPError(f"{name} must be >= 0, got {v!r}")
    elif v <= 0.0:
        raise DMPError(f"{name} must be > 0, got {v!r}")
    return v


def choice(name: str, value, allowed: tuple) -> str:
    """Check that ``value`` is one of ``allowed``."""
    if not isinstance(value, str) or value not in allowed:
        raise DMPError(f"{name} must be one of {allowed}, got {show(value)}")
    return value


def formulation(value) -> str:
    return choice("formulation", value, FORMULATIONS)


def train_method(value) -> str:
    return choice("train", value, TRAIN_METHODS)


def integrator(value) -> str:
    return choice("integrator", value, INTEGRATORS)


def initial_velocity(value) -> str:
    return choice("initial_velocity", value, INITIAL_VELOCITIES)


def branch(value) -> str:
    return choice("branch", value, BRANCHES)


def as_array(name: str, value, shape: tuple) -> np.ndarray:
    """Return a finite float64 copy of ``value`` with the given shape (``-1`` = any length)."""
    # the public layer's conversion: complex values, masked elements, ragged nesting and ints
    # beyond float64 are refused rather than cast (a runner's set_goal reaches here directly)
    a = np.array(as_float_array(value, name))
    if a.ndim != len(shape) or any(s != -1 and s != n for s, n in zip(shape, a.shape)):
        want = "(" + ", ".join("T" if s == -1 else str(s) for s in shape) + ")"
        raise DMPError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DMPError(f"{name} must contain only finite values")
    return a


def weight_set(name: str, value, shape: tuple) -> np.ndarray:
    """Weights of shape ``shape`` (``(N, D)``, or ``(B, N, D)`` for a batch): finite, and no
    coordinate's absolute weights summing beyond the floating-point range (the rule of a fit and
    of the model file: ``F(x)`` is a convex combination of the weights times ``x <= 1``)."""
    a = np.array(as_float_array(value, name))
    if a.shape != tuple(shape):
        raise DMPError(f"{name} must have shape {tuple(shape)}, got {a.shape}")
    items = a.reshape((-1,) + a.shape[-2:])
    for i, w in enumerate(items):
        where = f"item {i}: " if a.ndim == 3 else ""
        bad = np.argwhere(~np.isfinite(w))
        if bad.size:
            k, j = (int(v) for v in bad[0])
            raise DMPError(
                f"{name}: {where}kernel {k}, coordinate {j} is {w[k, j]!r}: weights must be finite"
            )
        with np.errstate(over="ignore"):
            sums = np.abs(w).sum(axis=0)
        if not np.all(np.isfinite(sums)):
            j = int(np.argmax(~np.isfinite(sums)))
            raise DMPError(
                f"{name}: {where}the absolute weights of coordinate {j} sum beyond the "
                "floating-point range, so the forcing term could overflow"
            )
    return a


def as_quaternion(name: str, value) -> np.ndarray:
    """A finite (4,) quaternion ``w, x, y, z`` with norm >= QUAT_MIN_NORM, normalised (math.md
    §1)."""
    q = as_array(name, value, (4,))
    s = float(np.max(np.abs(q)))
    n = s * float(np.linalg.norm(q / s)) if s > 0 else 0.0  # scaled: no overflow at 1e200
    if n < QUAT_MIN_NORM:
        raise DMPError(
            f"{name} must be a quaternion with norm >= {QUAT_MIN_NORM} (w, x, y, z), got norm {n!r}"
        )
    return (q / s) / np.linalg.norm(q / s)


def as_quaternions(name: str, value) -> np.ndarray:
    """A finite (T, 4) quaternion sequence, each row normalised (math.md §1)."""
    q = as_array(name, value, (-1, 4))
    s = np.max(np.abs(q), axis=1, keepdims=True)
    q = q / np.where(s > 0, s, 1.0)  # scaled first: no overflow for huge components
    n = np.linalg.norm(q, axis=1) * s[:, 0]
    bad = np.flatnonzero(n < QUAT_MIN_NORM)
    if bad.size:
        raise DMPError(
            f"{name}[{int(bad[0])}] has norm {float(n[bad[0]])!r}; quaternions must have norm "
            f">= {QUAT_MIN_NORM}"
        )
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def obstacle_gain(obstacles) -> float:
    """A bound ``k`` of the obstacles' term, linear in the velocity: ``‖C‖ <= k ‖v‖`` with
    ``k = M γ max φ e^{−βφ}`` over ``φ ∈ [0, π]`` (``M γ/(βe)``, or ``M γ π e^{−βπ}`` when
    ``β < 1/π``); 0 without obstacles. ``obstacles``: ``(centers (M, 3), gamma, beta)`` or None."""
    if obstacles is None:
        return 0.0
    centers, gamma, beta = obstacles
    per_radian = (
        1.0 / (beta * math.e) if beta * math.pi >= 1.0 else math.pi * math.exp(-beta * math.pi)
    )
    return float(len(centers)) * gamma * per_radian


def stable_step(
    alpha_z: float, beta_z: float, integrator: str, dt: float, tau: float, k: float = 0.0
) -> None:
    """Refuse a step for which Euler / RK4 would diverge on the linear part of the system.

    ``d/dt (y, z) = (1/τ) (M (y, z) + (0, u))`` with ``M = [[0, 1], [−α_zβ_z, −α_z]]`` and the
    obstacles' term ``u`` counted at its gain bound ``k`` (:func:`obstacle_gain`) as ``u = ik z``
    in the plane it turns ``z`` in, held over the step: a step maps ``w = (y, z)`` to
    ``P(hM) w + h Q(hM) (0, u)`` (Euler: ``P = I + X``, ``Q = I``; RK4: ``P`` the degree-4
    Taylor polynomial of the exponential, ``Q(X) = I + X/2 + X²/6 + X³/24``; ``h = dt/τ``), and
    the integration is stable when that 2 × 2 complex map's spectral radius is at most 1.
    """

    def eigenvalues(k: float) -> np.ndarray:
        # the roots of μ² + (α_z − ik)μ + α_zβ_z in closed form, as the compiled core computes
        # them: exact at the double root of critical damping (a companion matrix's are not)
        c = complex(alpha_z, -k)
        try:
            r = cmath.sqrt(c * c - 4.0 * alpha_z * beta_z)
        except OverflowError:
            return np.array([complex(math.inf, 0.0)] * 2)
        return np.array([(-c + r) / 2, (-c - r) / 2])

    mus = eigenvalues(k)

    def amplification(h: float) -> float:
        with np.errstate(all="ignore"):
            if k == 0.0 or integrator == "euler":
                # the map's eigenvalues are R(hμ): exact also at the double eigenvalue of
                # critical damping, where the 2 × 2 map's would carry an error of √ε
                z = h * mus
                r = 1 + z if integrator == "euler" else 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
                amp = np.abs(r)
                return float(np.max(amp)) if np.all(np.isfinite(amp)) else math.inf
            x = np.array([[0.0, h], [-h * alpha_z * beta_z, -h * alpha_z]])
            one = np.eye(2)
            x2 = x @ x
            x3 = x2 @ x
            p = one + x + x2 / 2 + x3 / 6 + x3 @ x / 24
            q = one + x / 2 + x2 / 6 + x3 / 24
            a = p.astype(complex)
            a[:, 1] += 1j * h * k * q[:, 1]
            if not np.all(np.isfinite(a)):
                return math.inf  # absurd gains or step: never stable
            amp = np.abs(np.linalg.eigvals(a))
        return float(np.max(amp)) if np.all(np.isfinite(amp)) else math.inf

    if amplification(dt / tau) <= 1.0 + 1e-12:  # the marginal |R| = 1 does not grow
        return
    # Both stability regions lie inside |hμ| < 4 (Euler: the disc |1 + z| <= 1; RK4 reaches
    # |z| ~ 2.8), so the bisection starts at most there: from a huge dt the 60 halvings would
    # not reach the boundary and would report 0 as the largest stable step.
    # (RK4 holding the obstacles' term is stable beyond 4/ρ of the eigenvalues with ``k``; its
    # bound is that of the plain system)
    bounding = mus if integrator == "euler" else eigenvalues(0.0)
    mu_max = float(np.max(np.abs(bounding)))
    lo, hi = 0.0, min(dt / tau, STABILITY_RADIUS / mu_max)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if amplification(mid) <= 1.0 + 1e-12 else (lo, mid)
    obstacles = f" and obstacles of steering gain up to {k!r}" if k > 0 else ""
    setting = f"tau = {tau!r} s with alpha_z = {alpha_z!r}, beta_z = {beta_z!r}{obstacles}"
    largest = lo * tau
    if not (largest > 0 and np.isfinite(largest) and largest >= np.finfo(float).tiny):
        gamma = ", and a smaller obstacle gamma" if k > 0 else ""
        raise DMPError(
            f"dt: no step size integrates {setting} stably: the gains are too large for "
            f"floating-point arithmetic; use gains of a usable size (alpha_z = 4 beta_z, e.g. 80 "
            f"and 20{gamma}) or a larger tau"
        )
    # shown rounded down to 5 digits, so that the advised step is itself accepted
    scale = 10.0 ** (math.floor(math.log10(largest)) - 4)
    shown = math.floor(largest / scale) * scale
    other = {
        ("euler", False): "integrator='rk4' or a larger tau",
        ("rk4", False): "a larger tau",
        ("euler", True): "integrator='rk4', a larger tau or a smaller obstacle gamma",
        ("rk4", True): "a larger tau or a smaller obstacle gamma",
    }[(integrator, k > 0)]
    raise DMPError(
        f"dt: dt = {dt!r} s is too large for {setting}: the {integrator} integration would "
        f"diverge; use dt <= {shown:.4e} s (or {other})"
    )


def scaled_norm(v: np.ndarray) -> float:
    """``||v||`` without overflow or underflow: scaled by the largest component first."""
    m = float(np.max(np.abs(v)))
    if m > 0 and np.isfinite(m):
        return m * float(np.linalg.norm(v / m))
    return float(np.linalg.norm(v))


def times(t: np.ndarray) -> None:
    """No time step below ``MIN_STEP_REL`` times the median step: a near-duplicate stamp makes
    the numerical derivatives over it meaningless."""
    d = np.diff(t)
    med = float(np.median(d))
    small = np.flatnonzero(d < MIN_STEP_REL * med)
    if small.size:
        k = int(small[0])
        raise DMPError(
            f"t: t[{k + 1}] - t[{k}] = {float(d[k])!r} s is less than {MIN_STEP_REL!r} of the "
            f"median step {med!r} s: a duplicated or mistimed sample; drop sample {k + 1} or "
            "resample the demonstration"
        )


def output_memory(items: int, samples: int, per_item: int, shared: int, state: int = 0) -> None:
    """Refuse a whole-trajectory call whose result and executions would exceed the memory
    limit: ``items`` rollouts of ``samples`` samples with ``per_item`` values each and
    ``state`` values of their own execution, plus ``shared`` values per sample (time, phase)."""
    per_rollout = samples * per_item + state
    nbytes = 8 * (per_rollout * items + samples * shared)
    if items <= 1:
        check_bytes(
            nbytes,
            f"a rollout of {samples} samples",
            "use a larger dt or a shorter duration, or step a runner from start(...)",
        )
    else:
        from dmpkit.limits import get_memory_limit

        fit = max(get_memory_limit() // (8 * per_rollout), 1)
        check_bytes(
            nbytes,
            f"a batch of {items} rollouts of {samples} samples",
            f"split the batch into chunks of at most {fit} items, or use a larger dt",
        )


#: Vectors of the dimension D an execution holds besides its law, and those a runner adds (as
#: the compiled core counts them, rust/dmpkit-core/src/execution.rs).
EXECUTION_VECTORS = 4 + 5 + 12 + 3
RUNNER_VECTORS = 5 + 5


def execution_values(dims: int, formulation: str, runner: bool) -> int:
    """The values one execution of a ``dims``-dimensional system holds: its law (``global``'s
    ``s_g R_g`` is ``D x D``; a runner keeps a spare law) and its state vectors."""
    law = 3 * dims + (dims * dims if formulation == "global" else dims)
    return (
        (2 if runner else 1) * law
        + EXECUTION_VECTORS * dims
        + (RUNNER_VECTORS * dims if runner else 0)
    )


def execution_memory(items: int, dims: int, formulation: str, runner: bool) -> None:
    """Refuse ``items`` executions whose state would exceed the memory limit (the compiled
    core's rule and message)."""
    what = (
        f"a {'runner' if runner else 'rollout'} of a {dims}-dimensional DMP ({formulation})"
        if items <= 1
        else f"{items} executions of a {dims}-dimensional DMP ({formulation})"
    )
    check_bytes(
        8 * execution_values(dims, formulation, runner) * max(items, 1),
        what,
        "use fewer dimensions, or formulation='original' or 'bio' (whose laws grow with D, "
        "where global's s_g R_g grows with D²)",
    )


#: Work values a fit holds per sample, per sample and dimension, and per kernel and dimension
#: (as the compiled core counts them: derivatives and targets per dimension; phase, stencil and
#: an orientation's quaternions and error curve per sample).
FIT_VALUES_PER_SAMPLE = 12
FIT_VALUES_PER_SAMPLE_AND_DIM = 4


def fit_memory(
    samples: int, n_kernels: int, train: str, ridge: float, parts: int = 1, dims: int = 3
) -> None:
    """Refuse a fit of ``samples`` samples of ``dims`` values whose work arrays (and
    least-squares system) exceed the memory limit."""
    values = samples * (FIT_VALUES_PER_SAMPLE + FIT_VALUES_PER_SAMPLE_AND_DIM * dims)
    values += (dims + 2) * n_kernels
    if train == "ls":
        rows = samples + (n_kernels if ridge > 0 else 0)
        values += 3 * rows * n_kernels + n_kernels**2 + 3 * rows
    hint = (
        "use fewer kernels, train='lwr', or a subsampled demonstration"
        if train == "ls"
        else "subsample the demonstration"
    )
    check_bytes(
        8 * values * parts,
        f"fitting {samples} samples of {dims} dimensions with {n_kernels} kernels "
        f"(train='{train}')",
        hint,
    )


class DegenerateExecution(DMPError):
    """``global`` asked to execute with the goal at the start (math.md §7): ``s_g = 0`` and no
    direction for ``R_g``. A goal filter passing the start keeps the last law instead."""


OVERFLOW_IN_STEP = (
    "the step would leave the range of floating-point numbers (the state overflows); the "
    "runner's state is unchanged: check the units of the start, goal and model, and tau"
)


OVERFLOW_AT_START = (
    "the motion overflows the range of floating-point numbers at its start: the start, goal or "
    "tau are too large for this model; check their units"
)
OVERFLOW_AT_GOAL = (
    "this goal makes the motion overflow the range of floating-point numbers; the goal is "
    "unchanged: check its units"
)


def finite_state(rhs, y, z, x, message: str = OVERFLOW_IN_STEP, tau: float = 1.0) -> None:
    """Refuse a runner state (start, step, goal change) that, or whose velocity ``z/τ`` or
    acceleration ``rhs/τ²`` (what the runner reports), is not finite."""
    with np.errstate(all="ignore"):
        r = rhs(y, z, x)
        ok = (
            np.all(np.isfinite(y))
            and np.all(np.isfinite(z))
            and np.all(np.isfinite(r))
            and np.all(np.isfinite(z / tau))
            and np.all(np.isfinite(r * (1.0 / (tau * tau))))
        )
    if not (ok and np.isfinite(x)):
        raise DMPError(message)


def usable_orientation(e, quat, omega, omega_dot) -> bool:
    """Whether an orientation runner's outputs are usable: finite, and the error within
    ``ORIENTATION_ERROR_MAX`` (beyond it ``exp(-e/2)`` is finite garbage)."""
    with np.errstate(all="ignore"):
        return bool(
            float(np.linalg.norm(e)) <= ORIENTATION_ERROR_MAX
            and np.all(np.isfinite(quat))
            and np.all(np.isfinite(omega))
            and np.all(np.isfinite(omega_dot))
        )


def finite_output(arrays, dt: float) -> None:
    """Refuse a rollout whose outputs overflowed, naming the first sample that is not finite."""
    first = None
    for a in arrays:
        rows = ~np.all(np.isfinite(a.reshape(a.shape[0], -1)), axis=1)
        if rows.any():
            k = int(np.argmax(rows))
            first = k if first is None else min(first, k)
    if first is not None:
        raise DMPError(
            f"the rollout overflows the range of floating-point numbers at sample {first} "
            f"(t = {first * dt!r} s): the start, goal, tau or the model's values are too large "
            "for this motion; check their units"
        )


def time_grid_size(duration_demo, tau_demo, dt, tau, duration) -> int:
    """Number of steps K of a rollout (ARCHITECTURE.md: ``K = floor(T_d tau/(tau_d dt) + 0.5)``).

    With ``duration`` given, ``K = floor(duration/dt + 0.5)`` (math.md §7 "Time grid").
    """
    if duration is None:
        k = duration_demo * tau / (tau_demo * dt) + 0.5
    else:
        k = duration / dt + 0.5
    if not (k < MAX_ROLLOUT_SAMPLES):
        raise DMPError(
            f"dt: a rollout of {k:.3g} samples is too long to return at once (limit "
            f"{MAX_ROLLOUT_SAMPLES}); use a larger dt, or step a runner from start(...)"
        )
    return int(math.floor(k))


def readonly(a) -> np.ndarray:
    """A read-only float64 copy."""
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a
