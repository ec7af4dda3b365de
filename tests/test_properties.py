"""Property-based tests (hypothesis): the compiled core equals the NumPy reference on random
inputs; R_g is a rotation taking n_d to n in every mode (and the degenerate draws math.md §5 calls
errors raise DMPError); the math.md §8 identities hold for the Rust core; `global` is frame
independent (rotating and translating the whole scene moves the execution with it) and scale
invariant, for position, orientation and both together; `original` is not frame independent.

Every expected value is computed independently of the execution under test: a reference
execution of the untransformed scene, transformed here in NumPy."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import bio_u, qconj, qexp, qmul
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import dmpkit

# `original` fitted to random demos may warn about a small coordinate; not the subject here
pytestmark = pytest.mark.filterwarnings("ignore::dmpkit.DMPWarning")

# -- tolerances ---------------------------------------------------------------------------------
#: Rust vs NumPy reference, relative to the compared quantity's size: the two engines compute the
#: same formulas in a different order (observed ~1e-13); the project's parity bar (README).
PARITY_RTOL = 1e-9
#: Frame independence / scale invariance / math.md §8, relative to the size of the compared
#: quantity:
#: the transformed execution is the same linear system in rotated coordinates, so it differs from
#: the rotated reference only by round-off accumulated over a few hundred steps (observed ~1e-14);
#: 1e-9 is the README's bar for the math.md §8 identities.
FRAME_RTOL = 1e-9
#: A rotation matrix: orthonormality and det are computed from unit vectors by a few products
#: (observed ~2e-15); R n_d = n likewise for directions away from the near-antiparallel `free`
#: case (see test_edge_cases for that one).
ROTATION_TOL = 1e-12
#: `original` executed in a rotated scene vs the rotated reference: per-axis scaling changes the
#: shape by a sizeable fraction of the motion (observed ~0.3 of ||g - y0|| for the example below);
#: anything above 5 % is "large", far above round-off.
NOT_INDEPENDENT_MIN = 0.05
#: Draws too close to a degenerate configuration are skipped: near n = -n_d the `free` half turn
#: is chosen with the world axes (math.md §5: n_d x e_j), hence by construction not frame
#: independent; near a workbench fallback or a planar normal parallel to n the rotation jumps.
#: 1e-2 keeps every draw at least ~0.6 degrees away from such a switch.
DEGENERACY_MARGIN = 1e-2

#: hypothesis: reproducible in CI (derandomize), no per-example deadline (the first call pays
#: for warm-up), few examples for the slow NumPy reference.
FAST = settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
SLOW = settings(FAST, max_examples=10)

FORMULATIONS = dmpkit.FORMULATIONS
INTEGRATORS = ("euler", "rk4")
PARAMS = dict(n_kernels=15, alpha_z=48.0, beta_z=12.0, alpha_x=4.61)
DT = 0.006


# -- helpers ------------------------------------------------------------------------------------
def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def quat_matrix(q) -> np.ndarray:
    """Rotation matrix of a (not necessarily unit) quaternion w x y z."""
    w, x, y, z = unit(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def min_jerk(t: np.ndarray) -> np.ndarray:
    u = (t - t[0]) / (t[-1] - t[0])
    return u**3 * (10 - 15 * u + 6 * u**2)


def position_demo(seed: int, planar: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A smooth random demo, 150-250 samples over 0.8-1.5 s, start and goal ~0.3-0.8 apart.
    ``planar``: the bumps lie (almost) in a plane through the chord, so the estimated demo
    normal is well defined and the demo turns with a clear sense."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, rng.uniform(0.8, 1.5), int(rng.integers(150, 251)))
    s = min_jerk(t)
    y0 = rng.uniform(-0.5, 0.5, 3)
    delta = unit(rng.normal(size=3)) * rng.uniform(0.3, 0.8)
    if planar:
        u = unit(np.cross(delta, rng.normal(size=3)))
        w = unit(np.cross(delta, u))
        a1 = rng.uniform(0.05, 0.15) * rng.choice([-1.0, 1.0])
        bumps = np.outer(a1 * np.sin(np.pi * s) + 0.03 * np.sin(2 * np.pi * s), u)
        bumps += np.outer(0.005 * np.sin(3 * np.pi * s), w)
    else:
        bumps = sum(
            np.outer(np.sin((j + 1) * np.pi * s), rng.normal(0.0, 0.06, 3)) for j in range(3)
        )
    return t, y0 + np.outer(s, delta) + bumps


def orientation_demo(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Q(t) = exp(phi(t)/2) (x) Q_base, phi from 0 to a 0.5-2.5 rad rotation plus a wobble that
    vanishes at both ends (so ||e_Q,0,d|| < pi)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, rng.uniform(0.8, 1.5), int(rng.integers(150, 251)))
    s = min_jerk(t)
    r_end = unit(rng.normal(size=3)) * rng.uniform(0.5, 2.5)
    phi = np.outer(s, r_end) + np.outer(np.sin(np.pi * s), rng.normal(0.0, 0.25, 3))
    return t, qmul(qexp(phi / 2), unit(rng.normal(size=4)))


def assert_close(actual, expected, what: str, rtol: float = FRAME_RTOL) -> None:
    """max |actual - expected| <= rtol * max(max |expected|, 1)."""
    a, b = np.asarray(actual, float), np.asarray(expected, float)
    assert a.shape == b.shape, f"{what}: shapes {a.shape} vs {b.shape}"
    scale = max(float(np.max(np.abs(b))), 1.0)
    dev = float(np.max(np.abs(a - b)))
    assert dev <= rtol * scale, f"{what}: max deviation {dev:.3e} (scale {scale:.3e})"


def assert_rotation_mapping(r: np.ndarray, n_d: np.ndarray, n: np.ndarray, what: str) -> None:
    assert r.shape == (3, 3), what
    assert np.max(np.abs(r.T @ r - np.eye(3))) <= ROTATION_TOL, f"{what}: not orthonormal"
    assert abs(np.linalg.det(r) - 1.0) <= ROTATION_TOL, f"{what}: det {np.linalg.det(r)}"
    dev = np.linalg.norm(r @ unit(n_d) - unit(n))
    assert dev <= ROTATION_TOL, f"{what}: ||R n_d - n|| = {dev:.3e}"


def rotation_vector(q) -> np.ndarray:
    """2 log(q) on the short branch (scalar part made non-negative)."""
    q = unit(q) * (1.0 if q[0] >= 0 else -1.0)
    v = q[1:]
    nv = np.linalg.norm(v)
    return np.zeros(3) if nv == 0 else 2.0 * np.arctan2(nv, q[0]) * v / nv


def projection_norm(v: np.ndarray, axis: np.ndarray) -> float:
    """||(I - a a^T) v|| / ||v|| for a unit axis a."""
    return float(np.linalg.norm(v - axis * (axis @ v)) / np.linalg.norm(v))


# -- strategies ---------------------------------------------------------------------------------
_coord = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
directions = st.tuples(_coord, _coord, _coord).filter(lambda v: np.linalg.norm(v) > 0.2).map(unit)
quaternions = (
    st.tuples(_coord, _coord, _coord, _coord).filter(lambda v: np.linalg.norm(v) > 0.2).map(unit)
)
points = st.tuples(*[st.floats(-1.0, 1.0)] * 3).map(np.array)
shifts = st.tuples(*[st.floats(-2.0, 2.0)] * 3).map(np.array)
seeds = st.integers(0, 2**31 - 1)
integrators = st.sampled_from(INTEGRATORS)
branches = st.sampled_from(dmpkit._constants.BRANCHES)


# == Rust equals the NumPy reference ==============================================================
@SLOW
@given(
    seed=seeds,
    formulation=st.sampled_from(FORMULATIONS),
    integrator=integrators,
    train=st.sampled_from(("lwr", "ls")),
    mode=st.sampled_from(("free", "workbench")),
    start=points,
    goal=points,
    tau_factor=st.floats(0.5, 2.0),
    iv=st.sampled_from(("zero", "demo")),
)
def test_rust_equals_reference_position(
    seed, formulation, integrator, train, mode, start, goal, tau_factor, iv
):
    assume(np.linalg.norm(goal - start) > 0.05)
    t, y = position_demo(seed)
    models = [
        dmpkit.PositionDMP(formulation=formulation, train=train, backend=b, **PARAMS).fit(t, y)
        for b in ("rust", "numpy")
    ]
    rotation = "free" if mode == "free" else dmpkit.Workbench((0.1, -0.3, 1.0))
    kw = dict(tau=tau_factor * t[-1], integrator=integrator, rotation=rotation, initial_velocity=iv)
    a, b = (m.rollout(start, goal, DT, **kw) for m in models)
    assert_close(models[0].weights, models[1].weights, "weights", PARITY_RTOL)
    for field in ("t", "pos", "vel", "acc", "phase"):
        assert_close(getattr(a, field), getattr(b, field), field, PARITY_RTOL)


@pytest.mark.slow
@SLOW
@given(
    seed=seeds,
    formulation=st.sampled_from(FORMULATIONS),
    integrator=integrators,
    q0=quaternions,
    qg=quaternions,
    branch=branches,
    tau_factor=st.floats(0.5, 2.0),
)
def test_rust_equals_reference_orientation(
    seed, formulation, integrator, q0, qg, branch, tau_factor
):
    # a start and goal half a turn apart have a round-off-decided sign sigma (math.md §7); a start
    # at
    # the goal is refused by `global`
    assume(0.05 < abs(q0 @ qg) < 0.999)
    t, q = orientation_demo(seed)
    models = [
        dmpkit.OrientationDMP(formulation=formulation, backend=b, **PARAMS).fit(t, q)
        for b in ("rust", "numpy")
    ]
    kw = dict(tau=tau_factor * t[-1], integrator=integrator, branch=branch)
    a, b = (m.rollout(q0, qg, DT, **kw) for m in models)
    for field in ("t", "quat", "omega", "omega_dot", "phase", "error"):
        assert_close(getattr(a, field), getattr(b, field), field, PARITY_RTOL)


@settings(FAST, max_examples=60)
@given(
    n_d=directions,
    n=directions,
    mode=st.sampled_from(("free", "workbench", "planar")),
    a=directions,
    b=directions,
)
def test_rust_equals_reference_scaling_rotation(n_d, n, mode, a, b):
    assume(np.linalg.norm(np.cross(n_d, n)) > DEGENERACY_MARGIN)
    if mode == "planar":
        assume(projection_norm(a, n) > DEGENERACY_MARGIN)
        assume(projection_norm(b, n_d) > DEGENERACY_MARGIN)
    rot = {"free": "free", "workbench": dmpkit.Workbench(a), "planar": dmpkit.Planar(a, b)}[mode]
    r = dmpkit.scaling_rotation(n_d, n, rot, backend="rust")
    ref = dmpkit.scaling_rotation(n_d, n, rot, backend="numpy")
    assert_close(r, ref, mode, PARITY_RTOL)


# == R_g of math.md §5
# ================================================================================
@settings(FAST, max_examples=200)
@given(n_d=directions, n=directions)
def test_free_rotation_is_the_minimal_rotation(n_d, n):
    assume(np.linalg.norm(np.cross(n_d, n)) > DEGENERACY_MARGIN)
    r = dmpkit.scaling_rotation(n_d, n, "free")
    assert_rotation_mapping(r, n_d, n, "free")
    axis = unit(np.cross(n_d, n))
    assert np.linalg.norm(r @ axis - axis) <= ROTATION_TOL  # about n_d x n
    # the angle is the angle between the directions: tr R = 1 + 2 cos(theta)
    assert abs(np.trace(r) - (1.0 + 2.0 * (n_d @ n))) <= ROTATION_TOL


@settings(FAST, max_examples=200)
@given(n_d=directions, n=directions, p_w=directions, length=st.floats(0.01, 100.0))
def test_workbench_rotation_axis_is_the_projected_normal(n_d, n, p_w, length):
    assume(np.linalg.norm(n - n_d) > DEGENERACY_MARGIN)
    p_hat = unit(n - n_d)
    assume(projection_norm(p_w, p_hat) > DEGENERACY_MARGIN)
    r = dmpkit.scaling_rotation(n_d, n, dmpkit.Workbench(length * p_w))
    assert_rotation_mapping(r, n_d, n, "workbench")
    k = unit(p_w - p_hat * (p_hat @ p_w))  # eq. 22: the axis in the bisecting plane nearest p_W
    assert np.linalg.norm(r @ k - k) <= ROTATION_TOL


@settings(FAST, max_examples=200)
@given(n_d=directions, n=directions, p_e=directions, p_d=directions)
def test_planar_rotation_maps_the_demo_plane_onto_the_execution_plane(n_d, n, p_e, p_d):
    assume(projection_norm(p_e, n) > DEGENERACY_MARGIN)
    assume(projection_norm(p_d, n_d) > DEGENERACY_MARGIN)
    r = dmpkit.scaling_rotation(n_d, n, dmpkit.Planar(p_e, demo_normal=p_d))
    assert_rotation_mapping(r, n_d, n, "planar")
    pe = unit(p_e - n * (n @ p_e))
    pd = unit(p_d - n_d * (n_d @ p_d))
    assert np.linalg.norm(r @ pd - pe) <= ROTATION_TOL


@settings(FAST, max_examples=40)
@given(
    n_d=directions,
    n=directions,
    along=st.floats(0.1, 10.0) | st.floats(-10.0, -0.1),
    off=st.floats(0.0, 0.9e-6),
    which=st.sampled_from(("exec", "demo")),
)
def test_planar_normal_parallel_to_its_direction_is_an_error(n_d, n, along, off, which):
    """math.md §5: a plane normal whose projection is <= 1e-6 of its norm is an error."""
    base, other = (n, n_d) if which == "exec" else (n_d, n)
    ortho = unit(np.cross(base, [0.3, -0.7, 0.2] if abs(base[2]) > 0.5 else [0.0, 0.0, 1.0]))
    bad = along * base + off * abs(along) * ortho
    good = unit(np.cross(other, [1.0, 2.0, 3.0]))  # perpendicular to its own direction
    spec = dmpkit.Planar(bad, good) if which == "exec" else dmpkit.Planar(good, bad)
    with pytest.raises(dmpkit.DMPError):
        dmpkit.scaling_rotation(n_d, n, spec)


@settings(FAST, max_examples=40)
@given(n_d=directions, n=directions, tilt=directions, angle=st.floats(1e-4, 3.0))
def test_custom_rotation_accepted_when_valid_refused_otherwise(n_d, n, tilt, angle):
    assume(np.linalg.norm(np.cross(n_d, n)) > DEGENERACY_MARGIN)
    good = dmpkit.scaling_rotation(n_d, n, "free")
    assert_close(dmpkit.scaling_rotation(n_d, n, good), good, "custom", ROTATION_TOL)
    # a rotation followed by a turn about an axis not along n: maps n_d elsewhere
    assume(np.linalg.norm(np.cross(tilt, n)) > 0.1)
    turn = quat_matrix(qexp(angle * tilt / 2))
    assume(np.linalg.norm(turn @ n - n) > 1e-5)
    with pytest.raises(dmpkit.DMPError):
        dmpkit.scaling_rotation(n_d, n, turn @ good)
    # not orthonormal: scaled by (1 + 1e-6)
    with pytest.raises(dmpkit.DMPError):
        dmpkit.scaling_rotation(n_d, n, good * (1.0 + 1e-6))
    # improper: a reflection that still maps n_d to n
    flip = np.eye(3) - 2.0 * np.outer(unit(np.cross(n_d, n)), unit(np.cross(n_d, n)))
    with pytest.raises(dmpkit.DMPError):
        dmpkit.scaling_rotation(n_d, n, flip @ good)


# == math.md §8 identities on the Rust core
# ==========================================================
@FAST
@given(
    seed=seeds,
    formulation=st.sampled_from(FORMULATIONS),
    integrator=integrators,
    mode=st.sampled_from(("free", "workbench", "planar")),
    start=points,
    goal=points,
    tau_factor=st.floats(0.5, 2.0),
    iv=st.sampled_from(("zero", "demo")),
)
def test_spec8_position_identities(
    seed, formulation, integrator, mode, start, goal, tau_factor, iv
):
    t, y = position_demo(seed)
    m = dmpkit.PositionDMP(formulation=formulation, **PARAMS).fit(t, y)
    y0d, gd = m.demo_start, m.demo_goal
    delta_d, delta = gd - y0d, goal - start
    assume(np.linalg.norm(delta) > 0.05)
    rot = {
        "free": "free",
        "workbench": dmpkit.Workbench((0.2, 0.1, 1.0)),
        "planar": dmpkit.Planar((0.0, 1.0, 0.3), demo_normal=(1.0, 0.2, 0.0)),
    }[mode]
    if formulation == "original":
        assume(np.min(np.abs(delta)) > 1e-3)  # (it would only warn; keep the draw well scaled)
    if formulation == "global":
        assume(np.linalg.norm(np.cross(unit(delta_d), unit(delta))) > DEGENERACY_MARGIN)
    if mode == "planar":
        assume(projection_norm(np.array([0.0, 1.0, 0.3]), unit(delta)) > DEGENERACY_MARGIN)
        assume(projection_norm(np.array([1.0, 0.2, 0.0]), unit(delta_d)) > DEGENERACY_MARGIN)
    kw = dict(tau=tau_factor * t[-1], integrator=integrator, rotation=rot, initial_velocity=iv)
    gen = m.rollout(start, goal, DT, **kw)
    # the reproduction r(t): the demo's own start and goal, R_g = I (a planar R_g would not be I)
    rep = m.rollout(y0d, gd, DT, **{**kw, "rotation": "free"})
    if formulation == "global":
        s_g = np.linalg.norm(delta) / np.linalg.norm(delta_d)
        mat = s_g * dmpkit.scaling_rotation(delta_d, delta, rot)
        expected = start + (rep.pos - y0d) @ mat.T
        vel, acc = rep.vel @ mat.T, rep.acc @ mat.T
    elif formulation == "original":
        mat = np.diag(delta / delta_d)
        expected = start + (rep.pos - y0d) @ mat.T
        vel, acc = rep.vel @ mat.T, rep.acc @ mat.T
    else:
        u = bio_u(len(gen.t), DT, kw["tau"], integrator, PARAMS)
        expected = rep.pos + (goal - gd) - np.outer(u, delta - delta_d)
        vel = acc = None
    assert_close(gen.pos, expected, "pos")
    if vel is not None:
        assert_close(gen.vel, vel, "vel")
        assert_close(gen.acc, acc, "acc")


@FAST
@given(
    seed=seeds,
    formulation=st.sampled_from(FORMULATIONS),
    integrator=integrators,
    mode=st.sampled_from(("free", "workbench")),
    q0=quaternions,
    qg=quaternions,
    branch=branches,
)
def test_spec8_orientation_identities(seed, formulation, integrator, mode, q0, qg, branch):
    assume(0.05 < abs(q0 @ qg) < 0.999)  # away from a round-off-decided sigma, and from e_Q,0 = 0
    t, q = orientation_demo(seed)
    m = dmpkit.OrientationDMP(formulation=formulation, **PARAMS).fit(t, q)
    e0d = m.demo_initial_error
    rot = "free" if mode == "free" else dmpkit.Workbench((0.0, 0.3, 1.0))
    kw = dict(integrator=integrator, rotation=rot, branch=branch)
    gen = m.rollout(q0, qg, DT, **kw)
    rep = m.rollout(m.demo_start, m.demo_goal, DT, **{**kw, "branch": "demo", "rotation": "free"})
    e0 = gen.error[0]
    if formulation == "original":
        assume(np.min(np.abs(e0)) > 1e-3)
        expected = rep.error * (e0 / e0d)
    elif formulation == "bio":
        u = bio_u(len(gen.t), DT, t[-1], integrator, PARAMS)
        expected = rep.error + np.outer(u, e0 - e0d)
    else:
        assume(np.linalg.norm(np.cross(unit(e0d), unit(e0))) > DEGENERACY_MARGIN)
        s_g = np.linalg.norm(e0) / np.linalg.norm(e0d)
        expected = s_g * rep.error @ dmpkit.scaling_rotation(e0d, e0, rot).T
    assert_close(gen.error, expected, "e_Q")
    # the output is exp(-e_Q/2) (x) Q_g' with Q(0) the caller's start: Q(t) Q(0)^-1 from e_Q
    q_goal = qmul(qexp(e0 / 2), gen.quat[0])
    assert_close(gen.quat, qmul(qexp(-gen.error / 2), q_goal), "quat")


# == frame independence and scale invariance (position) ==========================================
def _position_rotation(mode: str, a: np.ndarray, b: np.ndarray, rot: np.ndarray):
    """The rotation spec in the original scene and its image in the rotated scene."""
    if mode == "free":
        return "free", "free"
    if mode == "workbench":
        return dmpkit.Workbench(a), dmpkit.Workbench(rot @ a)
    if mode == "planar":
        return dmpkit.Planar(a, demo_normal=b), dmpkit.Planar(rot @ a, demo_normal=rot @ b)
    return dmpkit.Planar(a), dmpkit.Planar(rot @ a)  # demo normal estimated from the demo


@FAST
@given(
    seed=seeds,
    formulation=st.sampled_from(("global", "bio")),
    mode=st.sampled_from(("free", "workbench", "planar", "planar_auto")),
    p=quaternions,
    shift=shifts,
    start=points,
    goal=points,
    a=directions,
    b=directions,
    integrator=integrators,
)
def test_position_frame_independence(
    seed, formulation, mode, p, shift, start, goal, a, b, integrator
):
    """Rotating (A) and translating (b) the demo, start, goal, workbench and plane normals moves
    the execution rigidly: y'(t) = A y(t) + b, v' = A v, a' = A a. Holds for `global` in every
    R_g mode and for `bio` (which does not scale the shape at all)."""
    t, y = position_demo(seed, planar=mode == "planar_auto")
    rot = quat_matrix(p)
    delta = goal - start
    assume(np.linalg.norm(delta) > 0.05)
    n_d, n = unit(y[-1] - y[0]), unit(delta)
    assume(np.linalg.norm(np.cross(n_d, n)) > DEGENERACY_MARGIN)
    if mode == "workbench":
        assume(np.linalg.norm(n - n_d) > DEGENERACY_MARGIN)
        assume(projection_norm(a, unit(n - n_d)) > DEGENERACY_MARGIN)
    if mode.startswith("planar"):
        assume(projection_norm(a, n) > DEGENERACY_MARGIN)
        assume(projection_norm(b, n_d) > DEGENERACY_MARGIN)
    here, there = _position_rotation(mode, a, b, rot)
    kw = dict(integrator=integrator)
    m = dmpkit.PositionDMP(formulation=formulation, **PARAMS)
    ref = m.fit(t, y).rollout(start, goal, DT, rotation=here, **kw)
    moved = m.fit(t, y @ rot.T + shift).rollout(
        rot @ start + shift, rot @ goal + shift, DT, rotation=there, **kw
    )
    assert_close(moved.pos, ref.pos @ rot.T + shift, "pos")
    assert_close(moved.vel, ref.vel @ rot.T, "vel")
    assert_close(moved.acc, ref.acc @ rot.T, "acc")
    assert_close(moved.phase, ref.phase, "phase")


@FAST
@given(
    seed=seeds,
    formulation=st.sampled_from(FORMULATIONS),
    mode=st.sampled_from(("free", "workbench")),
    log_scale=st.floats(-3.0, 3.0),
    start=points,
    goal=points,
    integrator=integrators,
)
def test_position_scale_invariance(seed, formulation, mode, log_scale, start, goal, integrator):
    """Scaling demo, start and goal by lambda > 0 scales positions, velocities and
    accelerations by lambda (every formulation; `global` with free and workbench R_g)."""
    lam = 10.0**log_scale
    t, y = position_demo(seed)
    delta = goal - start
    assume(np.linalg.norm(delta) > 0.05)
    if formulation == "original":
        assume(np.min(np.abs(delta)) > 1e-3)
    rotation = "free" if mode == "free" else dmpkit.Workbench((0.3, 0.1, 1.0))
    m = dmpkit.PositionDMP(formulation=formulation, **PARAMS)
    kw = dict(integrator=integrator, rotation=rotation)
    ref = m.fit(t, y).rollout(start, goal, DT, **kw)
    big = m.fit(t, lam * y).rollout(lam * start, lam * goal, DT, **kw)
    for field in ("pos", "vel", "acc"):
        # relative comparison: divide by lambda so the tolerance is independent of the scale
        assert_close(getattr(big, field) / lam, getattr(ref, field), field)


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_position_translation_invariance_every_formulation(formulation):
    """Translation alone moves every formulation's execution with it (all use g - y0 only)."""
    t, y = position_demo(3)
    shift = np.array([1.5, -0.7, 2.2])
    start, goal = np.array([0.1, 0.2, -0.3]), np.array([-0.4, 0.6, 0.2])
    m = dmpkit.PositionDMP(formulation=formulation, **PARAMS)
    ref = m.fit(t, y).rollout(start, goal, DT)
    moved = m.fit(t, y + shift).rollout(start + shift, goal + shift, DT)
    assert_close(moved.pos, ref.pos + shift, "pos")
    assert_close(moved.vel, ref.vel, "vel")


def _rotated_original_deviation(rot: np.ndarray) -> float:
    """||original in the rotated scene - rotated original reference|| / ||g - y0||."""
    t, y = position_demo(5)
    start, goal = np.array([0.1, 0.2, -0.3]), np.array([-0.4, 0.6, 0.2])
    m = dmpkit.PositionDMP(formulation="original", **PARAMS)
    ref = m.fit(t, y).rollout(start, goal, DT)
    moved = m.fit(t, y @ rot.T).rollout(rot @ start, rot @ goal, DT)
    return float(np.max(np.linalg.norm(moved.pos - ref.pos @ rot.T, axis=1)))


def test_original_is_not_frame_independent():
    """Expected: `original` scales the forcing per world axis (diag(g - y0)), so rotating the
    scene by a generic rotation changes the executed shape, not just its pose. (An axis
    permutation is harmless, see the next test: the check can pass for `original`.)"""
    rot = quat_matrix(qexp(0.7 * unit([1.0, 2.0, -0.5]) / 2))
    dev = _rotated_original_deviation(rot)
    size = np.linalg.norm(np.array([-0.4, 0.6, 0.2]) - np.array([0.1, 0.2, -0.3]))
    assert dev > NOT_INDEPENDENT_MIN * size, f"deviation {dev:.3e} is not large"


def test_original_is_independent_of_axis_permutations():
    """A signed axis permutation commutes with diag(.), so `original` follows it exactly."""
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
    assert _rotated_original_deviation(rot) <= FRAME_RTOL


# == frame independence (orientation) =============================================================
@FAST
@given(
    seed=seeds,
    formulation=st.sampled_from(("global", "bio")),
    mode=st.sampled_from(("free", "workbench")),
    p=quaternions,
    q0=quaternions,
    qg=quaternions,
    normal=directions,
    integrator=integrators,
    branch=branches,
)
def test_orientation_world_frame_independence(
    seed, formulation, mode, p, q0, qg, normal, integrator, branch
):
    """Q <- P (x) Q for demo, start and goal (and the workbench normal rotated by R_P):
    Q'(t) = P (x) Q(t), omega' = R_P omega, omega_dot' = R_P omega_dot, e_Q' = R_P e_Q."""
    assume(0.05 < abs(q0 @ qg) < 0.999)
    t, q = orientation_demo(seed)
    rp = quat_matrix(p)
    m = dmpkit.OrientationDMP(formulation=formulation, **PARAMS)
    here, there = ("free", "free")
    if mode == "workbench":
        here, there = dmpkit.Workbench(normal), dmpkit.Workbench(rp @ normal)
    kw = dict(integrator=integrator, branch=branch)
    ref = m.fit(t, q).rollout(q0, qg, DT, rotation=here, **kw)
    e0d, e0 = unit(m.demo_initial_error), unit(ref.error[0])
    assume(np.linalg.norm(np.cross(e0d, e0)) > DEGENERACY_MARGIN)
    if mode == "workbench":
        assume(np.linalg.norm(e0 - e0d) > DEGENERACY_MARGIN)
        assume(projection_norm(normal, unit(e0 - e0d)) > DEGENERACY_MARGIN)
    moved = m.fit(t, qmul(p, q)).rollout(qmul(p, q0), qmul(p, qg), DT, rotation=there, **kw)
    assert_close(moved.quat, qmul(p, ref.quat), "quat")
    assert_close(moved.omega, ref.omega @ rp.T, "omega")
    assert_close(moved.omega_dot, ref.omega_dot @ rp.T, "omega_dot")
    assert_close(moved.error, ref.error @ rp.T, "error")


@FAST
@given(
    seed=seeds,
    formulation=st.sampled_from(FORMULATIONS),
    p=quaternions,
    q0=quaternions,
    qg=quaternions,
    integrator=integrators,
    branch=branches,
)
def test_orientation_tool_frame_invariance(seed, formulation, p, q0, qg, integrator, branch):
    """Q <- Q (x) P (a change of the tool frame) leaves e_Q unchanged: Q'(t) = Q(t) (x) P and the
    world-frame omega, omega_dot are identical, for every formulation."""
    assume(0.05 < abs(q0 @ qg) < 0.999)
    t, q = orientation_demo(seed)
    m = dmpkit.OrientationDMP(formulation=formulation, **PARAMS)
    kw = dict(integrator=integrator, branch=branch)
    ref = m.fit(t, q).rollout(q0, qg, DT, **kw)
    moved = m.fit(t, qmul(q, p)).rollout(qmul(q0, p), qmul(qg, p), DT, **kw)
    assert_close(moved.quat, qmul(ref.quat, p), "quat")
    for field in ("omega", "omega_dot", "error"):
        assert_close(getattr(moved, field), getattr(ref, field), field)


def test_orientation_original_is_not_frame_independent():
    """Expected: `original` scales e_Q per world axis by diag(e_Q,0), so P (x) Q is not followed."""
    t, q = orientation_demo(8)
    p = qexp(0.9 * unit([0.3, -1.0, 0.4]) / 2)
    q0, qg = unit([0.9, 0.1, -0.2, 0.3]), unit([0.5, -0.4, 0.6, 0.1])
    m = dmpkit.OrientationDMP(formulation="original", **PARAMS)
    ref = m.fit(t, q).rollout(q0, qg, DT)
    moved = m.fit(t, qmul(p, q)).rollout(qmul(p, q0), qmul(p, qg), DT)
    rp = quat_matrix(p)
    dev = np.max(np.linalg.norm(moved.error - ref.error @ rp.T, axis=1))
    assert dev > NOT_INDEPENDENT_MIN * np.linalg.norm(ref.error[0])


# == frame independence (pose) ====================================================================
@settings(FAST, max_examples=30)
@given(
    seed=seeds,
    p=quaternions,
    shift=shifts,
    start=points,
    goal=points,
    q0=quaternions,
    qg=quaternions,
    normal=directions,
)
def test_cartesian_rigid_motion_of_the_world(seed, p, shift, start, goal, q0, qg, normal):
    """A rigid motion (R_P, b) of the world frame applied to the whole pose scene, with the
    workbench normal rotated for both parts: the `global` pose execution moves with it."""
    assume(np.linalg.norm(goal - start) > 0.05 and 0.05 < abs(q0 @ qg) < 0.999)
    t, y = position_demo(seed)
    _, q = orientation_demo(seed + 1)
    q = q[np.round(np.linspace(0, len(q) - 1, len(t))).astype(int)]
    rp = quat_matrix(p)
    m = dmpkit.CartesianDMP(**PARAMS)
    ref = m.fit(t, y, q).rollout(start, goal, q0, qg, DT, rotation=dmpkit.Workbench(normal))
    # the directions both R_g see: positions g - y0, orientations e_Q,0 (short way here)
    pairs = [
        (unit(y[-1] - y[0]), unit(goal - start)),
        (
            unit(m._engine.orientation.demo_initial_error),
            unit(rotation_vector(qmul(qg, qconj(q0)))),
        ),
    ]
    for n_d, n in pairs:
        assume(np.linalg.norm(n - n_d) > DEGENERACY_MARGIN)
        assume(projection_norm(normal, unit(n - n_d)) > DEGENERACY_MARGIN)
    moved = m.fit(t, y @ rp.T + shift, qmul(p, q)).rollout(
        rp @ start + shift,
        rp @ goal + shift,
        qmul(p, q0),
        qmul(p, qg),
        DT,
        rotation=dmpkit.Workbench(rp @ normal),
    )
    assert_close(moved.pos, ref.pos @ rp.T + shift, "pos")
    assert_close(moved.vel, ref.vel @ rp.T, "vel")
    assert_close(moved.acc, ref.acc @ rp.T, "acc")
    assert_close(moved.quat, qmul(p, ref.quat), "quat")
    assert_close(moved.omega, ref.omega @ rp.T, "omega")
    assert_close(moved.omega_dot, ref.omega_dot @ rp.T, "omega_dot")


def test_helpers_are_consistent():
    """The helpers this file's expectations rest on: quat_matrix is the rotation of q (x) v (x)
    conj(q), and P (x) Q has rotation matrix R_P R_Q."""
    rng = np.random.default_rng(0)
    for _ in range(10):
        a, b, v = unit(rng.normal(size=4)), unit(rng.normal(size=4)), rng.normal(size=3)
        rotated = qmul(qmul(a, np.concatenate([[0.0], v])), qconj(a))[1:]
        np.testing.assert_allclose(quat_matrix(a) @ v, rotated, atol=1e-14)
        np.testing.assert_allclose(
            quat_matrix(qmul(a, b)), quat_matrix(a) @ quat_matrix(b), atol=1e-14
        )
