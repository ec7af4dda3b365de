"""Hardening of the pure-Python layer: time stamps (datetime/timedelta, near duplicates, masked
arrays), complex and huge inputs, truncated echoes of user values, scale-free plane normals,
atomic saves, bounded and UTF-8-checked loads, transactional fits, and copy/pickle of models.

Anything that could hang or exhaust memory runs in a child process with a timeout (and, where
memory could blow up, an address-space limit), so a regression fails the test instead of the
machine."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest
from helpers import BACKENDS, N_KERNELS, Q0, QG, Y0, C, G, O, P, Q, T, Y, fitted

import dmpkit
from dmpkit import _validate

#: A child process that has not finished after this long is hung (each does < 5 s of work).
CHILD_TIMEOUT_S = 120.0
#: Address space a memory-bounded child may add to what it has after its imports: far below the
#: gigabytes an unbounded read or allocation would take, far above what the work needs.
CHILD_EXTRA_ADDRESS_SPACE = 512 << 20
#: 500 Hz, the sample rate of the shipped demonstrations.
DT_500HZ = 0.002
#: Relative agreement of R_g for a unit normal and the same normal scaled by 1e±300: the scaled
#: normal is divided by its largest component first, which rounds at most once per component.
SCALE_FREE_RTOL = 4 * np.finfo(float).eps
#: An error message echoing a user value stays readable: the value's echo is cut to
#: SHOW_MAX_CHARS, the rest of the message is a sentence or two.
MAX_MESSAGE_CHARS = 600


def run_child(code: str, *, memory_bound: bool = False) -> str:
    """Runs ``code`` in a fresh interpreter (after ``import dmpkit``) and returns its stdout;
    fails the test on a non-zero exit or a timeout. With ``memory_bound`` the child's address
    space is capped at its size after the imports plus CHILD_EXTRA_ADDRESS_SPACE."""
    prelude = textwrap.dedent(
        f"""
        import os, resource, sys
        import numpy as np
        import dmpkit
        if {memory_bound!r}:
            with open("/proc/self/status") as fh:
                vm = next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmSize:"))
            cap = vm + {CHILD_EXTRA_ADDRESS_SPACE}
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
        """
    )
    proc = subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=CHILD_TIMEOUT_S,
        cwd=str(__import__("pathlib").Path(__file__).parent),
    )
    assert proc.returncode == 0, f"child failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def demo_at(t):
    """The conftest demo's shape resampled at the time stamps ``t`` (any spacing)."""
    s = (t - t[0]) / (t[-1] - t[0])
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    y = Y0 + mj[:, None] * (G - Y0) + 0.05 * np.sin(np.pi * s)[:, None] * np.array([0, 1.0, 1])
    q = np.array([np.interp(s, T / T[-1], Q[:, j]) for j in range(4)]).T
    return y, q


# ==============================================================================================
# time stamps


def _500hz_with_inserted(after: int, stamp: float) -> np.ndarray:
    t = np.arange(501) * DT_500HZ
    return np.insert(t, after + 1, stamp)


NEAR_DUPLICATES = [
    pytest.param(_500hz_with_inserted(200, 200 * DT_500HZ + 1e-9), id="1ns-step"),
    pytest.param(_500hz_with_inserted(200, np.nextafter(200 * DT_500HZ, 1.0)), id="1ulp-step"),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("t", NEAR_DUPLICATES)
@pytest.mark.parametrize("kind", ["position", "orientation", "cartesian"])
def test_near_duplicate_time_stamp_is_refused_naming_the_index(backend, t, kind):
    y, q = demo_at(t)
    fit = {
        "position": lambda: P(backend).fit(t, y),
        "orientation": lambda: O(backend).fit(t, q),
        "cartesian": lambda: C(backend).fit(t, y, q),
    }[kind]
    with pytest.raises(dmpkit.DMPError) as info:
        fit()
    msg = str(info.value)
    assert msg.startswith("t: the step from t[200] = 0.4 to t[201] = "), msg
    median = float(np.median(np.diff(t)))  # 0.002 up to the round-off of the stamps
    assert abs(median - DT_500HZ) < 1e-15
    assert f"median step {median!r} s" in msg and "drop the duplicate sample t[201]" in msg


@pytest.mark.parametrize("backend", BACKENDS)
def test_time_stamps_with_jitter_from_half_to_twice_the_step_are_accepted(backend):
    rng = np.random.default_rng(7)
    steps = DT_500HZ * rng.uniform(0.5, 2.0, 500)
    steps[:2] = (0.5 * DT_500HZ, 2.0 * DT_500HZ)  # both extremes present
    t = np.concatenate([[0.0], np.cumsum(steps)])
    y, q = demo_at(t)
    m = C(backend).fit(t, y, q)
    assert m.fitted and np.all(np.isfinite(m.weights))


@pytest.mark.parametrize("backend", BACKENDS)
def test_near_duplicate_threshold_is_min_step_rel_of_the_median(backend):
    from dmpkit._constants import MIN_STEP_REL

    for ratio, refused in ((0.99 * MIN_STEP_REL, True), (1.01 * MIN_STEP_REL, False)):
        t = _500hz_with_inserted(300, 300 * DT_500HZ + ratio * DT_500HZ)
        y, _ = demo_at(t)
        if refused:
            with pytest.raises(dmpkit.DMPError, match=r"^t: the step from t\[300\]"):
                P(backend).fit(t, y)
        else:
            assert P(backend).fit(t, y).fitted


def _stamps_ns():
    # 500 Hz with sub-microsecond offsets, in 2024: as float seconds since the epoch these
    # would round to ~240 ns, so only an integer-exact conversion reproduces them
    offsets = np.arange(301) * 2_000_000 + (np.arange(301) % 7) * 37
    return np.datetime64("2024-05-01T12:00:00", "ns") + offsets.astype("m8[ns]"), offsets


def test_datetime64_stamps_are_exact_seconds_from_the_first_sample():
    stamps, offsets = _stamps_ns()
    expected = offsets / 1e9
    np.testing.assert_array_equal(_validate.as_times(stamps), expected)
    np.testing.assert_array_equal(_validate.as_times(stamps - stamps[0]), expected)  # m8[ns]
    np.testing.assert_array_equal(_validate.as_times(list(stamps)), expected)
    days = np.array(["2020-01-01", "2020-01-02", "2020-01-04"], dtype="M8[D]")
    np.testing.assert_array_equal(_validate.as_times(days), [0.0, 86400.0, 259200.0])
    months = np.array(["2020-01", "2020-02", "2020-03"], dtype="M8[M]")  # 31 and 29 days
    np.testing.assert_array_equal(_validate.as_times(months), [0.0, 2678400.0, 5184000.0])
    ms10 = np.array([0, 1, 3], dtype="m8[10ms]")
    np.testing.assert_array_equal(_validate.as_times(ms10), [0.0, 0.01, 0.03])


@pytest.mark.parametrize("backend", BACKENDS)
def test_fit_on_datetime_stamps_equals_fit_on_their_seconds(backend):
    stamps, offsets = _stamps_ns()
    seconds = offsets / 1e9
    y, q = demo_at(seconds)
    a = C(backend).fit(stamps, y, q)
    b = C(backend).fit(seconds, y, q)
    np.testing.assert_array_equal(a.weights, b.weights)
    np.testing.assert_array_equal(a.orientation_weights, b.orientation_weights)
    assert a.duration_demo == b.duration_demo == offsets[-1] / 1e9


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "t, regex",
    [
        pytest.param(
            np.array(["2020-01-01", "NaT", "2020-01-03"], dtype="M8[D]"),
            r"^t: contains NaT \(a missing time stamp\) at index 1",
            id="NaT",
        ),
        pytest.param(
            np.array([0, 1, 2], dtype="m8[M]"),
            r"^t: a timedelta64\[M\] array has no fixed length in seconds",
            id="months",
        ),
        pytest.param(
            np.array([0, 1, 2], dtype="m8"),
            r"^t: a timedelta64 array has no fixed length in seconds",
            id="no-unit",
        ),
        pytest.param(
            np.array([__import__("datetime").datetime(2020, 1, 1, 0, 0, s) for s in range(3)]),
            r"(?s)^t: cannot be converted.*datetime64 / timedelta64 array",
            id="datetime-objects",
        ),
    ],
)
def test_bad_datetime_stamps_are_clear_errors(backend, t, regex):
    with pytest.raises(dmpkit.DMPError, match=regex):
        P(backend).fit(t, Y[:3])


# ==============================================================================================
# masked arrays


def _masked(a, index):
    m = np.ma.masked_array(np.array(a, dtype=float), mask=False)
    m[index] = np.ma.masked
    return m


MASKED = [
    ("t", r"^t: a masked array .*first at index 7", lambda b: P(b).fit(_masked(T, 7), Y)),
    ("y", r"^y: .*first at index \(4, 2\)", lambda b: P(b).fit(T, _masked(Y, (4, 2)))),
    ("q", r"^q: .*first at index \(9, 0\)", lambda b: O(b).fit(T, _masked(Q, (9, 0)))),
    ("start", r"^start: .*index 1", lambda b: fitted("position", b).rollout(_masked(Y0, 1), G)),
    ("goal", r"^goal: .*index 0", lambda b: fitted("position", b).start(Y0, _masked(G, 0))),
    (
        "starts",
        r"^starts: .*index \(1, 1\)",
        lambda b: fitted("position", b).rollout_batch(_masked([Y0, Y0], (1, 1)), [G, G]),
    ),
    (
        "q_goal",
        r"^q_goal: .*index 3",
        lambda b: fitted("orientation", b).rollout(Q0, _masked(QG, 3)),
    ),
    (
        "workbench-normal",
        r"^rotation\.normal: .*index 2",
        lambda b: fitted("position", b).rollout(
            Y0, G, rotation=dmpkit.Workbench(_masked([0, 0, 1], 2))
        ),
    ),
    (
        "rotation-matrix",
        r"^rotation: .*index \(0, 1\)",
        lambda b: fitted("position", b).rollout(Y0, G, rotation=_masked(np.eye(3), (0, 1))),
    ),
    (
        "scaling_rotation",
        r"^new_dir: .*index 0",
        lambda b: dmpkit.scaling_rotation([1, 0, 0], _masked([0, 1, 0], 0), backend=b),
    ),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("regex, call", [pytest.param(r, c, id=i) for i, r, c in MASKED])
def test_masked_elements_are_refused_naming_the_argument(backend, regex, call):
    with pytest.raises(dmpkit.DMPError, match=regex) as info:
        call(backend)
    assert "fill or drop masked samples" in str(info.value)


@pytest.mark.parametrize("backend", BACKENDS)
def test_masked_arrays_without_masked_elements_are_their_data(backend):
    def ma(a):
        return np.ma.masked_array(np.array(a, dtype=float), mask=False)

    a = C(backend).fit(ma(T), ma(Y), ma(Q)).rollout(ma(Y0), ma(G), ma(Q0), ma(QG), 0.01)
    b = fitted("cartesian", backend).rollout(Y0, G, Q0, QG, 0.01)
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.quat, b.quat)


# ==============================================================================================
# complex input


COMPLEX = [
    (
        "custom-matrix",
        lambda b: fitted("position", b).rollout(Y0, G, rotation=np.eye(3) * (1 + 0j)),
    ),
    (
        "custom-matrix-list",
        lambda b: fitted("position", b).rollout(Y0, G, rotation=(np.eye(3) * (1 + 0j)).tolist()),
    ),
    (
        "workbench-normal",
        lambda b: fitted("position", b).rollout(Y0, G, rotation=dmpkit.Workbench([0, 0, 1 + 0j])),
    ),
    (
        "planar-exec-normal",
        lambda b: fitted("position", b).rollout(
            Y0, G, rotation=dmpkit.Planar(np.array([0, 0, 1], dtype=complex))
        ),
    ),
    (
        "planar-demo-normal",
        lambda b: fitted("position", b).rollout(
            Y0, G, rotation=dmpkit.Planar([0, 0, 1], np.array([0, 1j, 1]))
        ),
    ),
    (
        "orientation-workbench",
        lambda b: fitted("orientation", b).rollout(Q0, QG, rotation=dmpkit.Workbench([1j, 0, 1])),
    ),
    (
        "scaling_rotation-matrix",
        lambda b: dmpkit.scaling_rotation([1, 0, 0], [1, 0, 0], np.eye(3) + 0j, backend=b),
    ),
    ("t", lambda b: P(b).fit(T + 0j, Y)),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("call", [pytest.param(c, id=i) for i, c in COMPLEX])
def test_complex_input_is_refused_without_a_complex_warning(backend, call):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a ComplexWarning would fail here
        with pytest.raises(dmpkit.DMPError, match=r"complex values are not accepted"):
            call(backend)


# ==============================================================================================
# scale-free plane normals


def _r_g(backend, normal_scale, kind):
    n_d, n = [1.0, 0.2, -0.1], [0.3, 1.0, 0.4]
    if kind == "workbench":
        rot = dmpkit.Workbench(normal_scale * np.array([0.1, 0.2, 1.0]))
    else:
        rot = dmpkit.Planar(
            normal_scale * np.array([0.3, -0.2, 1.0]), normal_scale * np.array([0.0, 0.1, 1.0])
        )
    return dmpkit.scaling_rotation(n_d, n, rot, backend=backend)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kind", ["workbench", "planar"])
@pytest.mark.parametrize("scale", [1e300, 1e-300])
def test_scaling_rotation_does_not_depend_on_the_normal_length(backend, kind, scale):
    unit = _r_g(backend, 1.0, kind)
    scaled = _r_g(backend, scale, kind)
    np.testing.assert_allclose(scaled, unit, rtol=0, atol=SCALE_FREE_RTOL)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scale", [1e300, 1e-300])
def test_scaling_rotation_does_not_depend_on_the_direction_lengths(backend, scale):
    unit = dmpkit.scaling_rotation([1.0, 0.2, -0.1], [0.3, 1.0, 0.4], backend=backend)
    scaled = dmpkit.scaling_rotation(
        scale * np.array([1.0, 0.2, -0.1]), scale * np.array([0.3, 1.0, 0.4]), backend=backend
    )
    np.testing.assert_allclose(scaled, unit, rtol=0, atol=SCALE_FREE_RTOL)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scale", [1e300, 1e-300])
def test_rollouts_do_not_depend_on_the_normal_length(backend, scale):
    m = fitted("cartesian", backend)
    goal = G + [0.0, 0.2, 0.3]
    for rot in (dmpkit.Workbench, lambda n: dmpkit.Planar(n, [0.0, 0.0, 1.0])):
        a = m.rollout(Y0, goal, Q0, QG, 0.01, rotation=rot(np.array([0.2, -0.3, 1.0])))
        b = m.rollout(Y0, goal, Q0, QG, 0.01, rotation=rot(scale * np.array([0.2, -0.3, 1.0])))
        np.testing.assert_allclose(b.pos, a.pos, rtol=0, atol=SCALE_FREE_RTOL * 10)
        np.testing.assert_allclose(b.quat, a.quat, rtol=0, atol=SCALE_FREE_RTOL * 10)


def test_reference_rotation_is_scale_free_when_called_directly():
    from dmpkit.reference import scaling_rotation as ref

    n_d, n = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.6, 0.8])
    for spec in (
        lambda s: ("workbench", s * np.array([0.1, 0.2, 1.0]), None, None),
        lambda s: ("planar", s * np.array([0.3, -0.2, 1.0]), s * np.array([0, 0.1, 1.0]), None),
    ):
        unit = ref(n_d, n, spec(1.0))
        for scale in (1e300, 1e-300):
            np.testing.assert_allclose(ref(n_d, n, spec(scale)), unit, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "backend",
    [
        "rust",
        "numpy",
    ],
)
@pytest.mark.parametrize("dt", [1e30, 1e300])
def test_a_huge_runner_step_suggests_the_largest_stable_step(backend, dt):
    """The refusal of a huge step names the largest stable one (4 tau / alpha_z for critically
    damped Euler), not 0, so following the advice works."""
    m = fitted("position", backend)
    with pytest.raises(dmpkit.DMPError, match=r"use dt <= ") as info:
        m.start(Y0, G).step(dt)
    suggested = float(str(info.value).split("use dt <= ")[1].split(" ")[0])
    assert suggested == pytest.approx(4 * m.tau_demo / m.params["alpha_z"], rel=1e-3)
    m.start(Y0, G).step(suggested)


# ==============================================================================================
# huge and odd Python values: DMPError, never OverflowError / TypeError / IndexError / ValueError


def _robot():
    from dmpkit.robots import KukaLWR4

    return KukaLWR4()


def _clik_setup():
    """A short CartesianDMP execution on the LWR 4+ and the IK of its start pose."""
    from dmpkit import clik

    t = np.linspace(0.0, 1.0, 201)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    y = np.array([0.5, -0.1, 0.4]) + s[:, None] * np.array([0.0, 0.2, 0.0])
    th = 0.4 * s
    q = np.stack([0 * th, -np.sin(th / 2), np.cos(th / 2), 0 * th], axis=1)
    dmp = dmpkit.CartesianDMP(n_kernels=20).fit(t, y, q)
    ctraj = dmp.rollout(y[0], [0.5, 0.2, 0.3], q[0], q[-1], dt=0.01)
    robot = _robot()
    q0 = clik.initial_configuration(robot, ctraj)
    return dmp, ctraj, robot, q0, y, q


_CLIK: dict = {}


def clik_setup():
    if not _CLIK:
        _CLIK["v"] = _clik_setup()
    return _CLIK["v"]


HUGE = 10**400
HUGE_CASES = [
    ("n_kernels", r"^n_kernels must be an integer", lambda b: P(b, n_kernels=HUGE)),
    ("n_kernels-10**5000", r"^n_kernels must be", lambda b: P(b, n_kernels=10**5000)),
    ("n_kernels-negative", r"^n_kernels must be", lambda b: P(b, n_kernels=-HUGE)),
    ("alpha_z", r"^alpha_z must be a finite number > 0", lambda b: P(b, alpha_z=HUGE)),
    ("beta_z", r"^beta_z must be", lambda b: O(b, beta_z=HUGE)),
    ("alpha_x", r"^alpha_x must be", lambda b: C(b, alpha_x=HUGE)),
    ("kernel_width", r"^kernel_width must be", lambda b: P(b, kernel_width=HUGE)),
    ("ridge", r"^ridge must be a finite number >= 0", lambda b: P(b, ridge=HUGE)),
    (
        "dt",
        r"^dt must be a finite number > 0",
        lambda b: fitted("position", b).rollout(Y0, G, HUGE),
    ),
    ("dt-negative", r"^dt must be", lambda b: fitted("position", b).rollout(Y0, G, -HUGE)),
    ("tau", r"^tau must be", lambda b: fitted("orientation", b).rollout(Q0, QG, tau=HUGE)),
    (
        "duration",
        r"^duration must be",
        lambda b: fitted("cartesian", b).rollout(Y0, G, Q0, QG, duration=HUGE),
    ),
    ("batch-dt", r"^dt must be", lambda b: fitted("position", b).rollout_batch([Y0], [G], HUGE)),
    ("runner-tau", r"^tau must be", lambda b: fitted("position", b).start(Y0, G, tau=HUGE)),
    ("fit-tau", r"^tau must be", lambda b: P(b).fit(T, Y, tau=HUGE)),
    (
        "start",
        r"^start: cannot be converted",
        lambda b: fitted("position", b).rollout([HUGE, 0, 0], G),
    ),
    (
        "y-ragged",
        r"^y: cannot be converted",
        lambda b: P(b).fit(T[:2].tolist() + [2.0], [[0, 0, 0], [1, 1]] + [[2, 2, 2]]),
    ),
    ("t-ragged", r"^t: cannot be converted", lambda b: P(b).fit([[0.0], [1.0, 2.0], [3.0]], Y[:3])),
    ("t-huge", r"^t: cannot be converted", lambda b: P(b).fit([0, 1, HUGE], Y[:3])),
    (
        "workbench-normal",
        r"^rotation\.normal: cannot be converted",
        lambda b: fitted("position", b).rollout(Y0, G, rotation=dmpkit.Workbench([HUGE, 0, 1])),
    ),
    (
        "custom-matrix",
        r"^rotation: expected 'free', Workbench, Planar or a \(3, 3\) rotation matrix",
        lambda b: fitted("position", b).rollout(
            Y0, G, rotation=[[HUGE, 0, 0], [0, 1, 0], [0, 0, 1]]
        ),
    ),
    (
        "scaling_rotation",
        r"^demo_dir: cannot be converted",
        lambda b: dmpkit.scaling_rotation([HUGE, 0, 0], [0, 1, 0], backend=b),
    ),
    (
        "runner-set_goal",
        r"^goal",
        lambda b: fitted("position", b).start(Y0, G).set_goal([HUGE, 0, 0]),
    ),
    ("runner-step", r"^dt", lambda b: fitted("position", b).start(Y0, G).step(HUGE)),
    (
        "to_scalar_last",
        r"^q: cannot be converted",
        lambda b: dmpkit.to_scalar_last([HUGE, 0, 0, 1]),
    ),
    (
        "to_scalar_first-ragged",
        r"^q: cannot be converted",
        lambda b: dmpkit.to_scalar_first([[1, 0, 0, 0], [1]]),
    ),
    (
        "metrics-plane_deviation",
        r"^normal: cannot be converted",
        lambda b: dmpkit.metrics.plane_deviation(Y, Y0, [HUGE, 0, 1]),
    ),
    (
        "metrics-global_scaling",
        r"^new_dir: cannot be converted",
        lambda b: dmpkit.metrics.global_scaling([1, 0, 0], [0, HUGE, 0]),
    ),
    (
        "metrics-axis_angle-ragged",
        r"^rotation_matrix: cannot be converted",
        lambda b: dmpkit.metrics.axis_angle([[1, 0, 0], [0, 1], [0, 0, 1]]),
    ),
    (
        "metrics-axis_angle-nan",
        r"^rotation_matrix: contains NaN",
        lambda b: dmpkit.metrics.axis_angle(np.full((3, 3), np.nan)),
    ),
    (
        "metrics-angular_velocity",
        r"^t: cannot be converted",
        lambda b: dmpkit.metrics.angular_velocity([0, 1, HUGE], Q[:3]),
    ),
]
for _name in ("kp", "ko", "damping", "pos_tol", "ori_tol", "dt"):
    HUGE_CASES.append(
        (
            f"track-{_name}",
            rf"^{_name} must be a finite number",
            lambda b, n=_name: dmpkit.clik.track(
                clik_setup()[2], clik_setup()[3], clik_setup()[1], **{n: HUGE}
            ),
        )
    )
HUGE_CASES += [
    (
        "track-steps-float",
        r"^steps must be an integer >= 1",
        lambda b: dmpkit.clik.track(
            clik_setup()[2], clik_setup()[3], clik_setup()[0].start(Y0, G, Q0, QG), steps=1e30
        ),
    ),
    (
        "track-duration",
        r"^duration must be a finite number",
        lambda b: dmpkit.clik.track(
            clik_setup()[2], clik_setup()[3], clik_setup()[0].start(Y0, G, Q0, QG), duration=HUGE
        ),
    ),
    (
        "track-duration-over-dt",
        r"^duration: .* more control steps than can be counted",
        lambda b: dmpkit.clik.track(
            clik_setup()[2],
            clik_setup()[3],
            clik_setup()[0].start(Y0, G, Q0, QG),
            duration=1e300,
            dt=1e-300,
        ),
    ),
    (
        "track-q0",
        r"^q0: cannot be converted",
        lambda b: dmpkit.clik.track(clik_setup()[2], [HUGE] * 7, clik_setup()[1]),
    ),
    (
        "track-workbench-normal",
        r"^workbench normal: cannot be converted",
        lambda b: dmpkit.clik.track(
            clik_setup()[2], clik_setup()[3], clik_setup()[1], workbench=((0, 0, 0), (0, 0, HUGE))
        ),
    ),
    (
        "damped_pinv",
        r"^jacobian: cannot be converted",
        lambda b: dmpkit.clik.damped_pinv([[HUGE, 0], [0, 1]]),
    ),
]
for _name, _value, _regex in (
    ("tol", HUGE, r"^tol must be a finite number > 0"),
    ("margin", HUGE, r"^margin must be a finite number >= 0"),
    ("max_iter", HUGE, r"^max_iter must be an integer in \[1, "),
    ("max_iter", 2.5, r"^max_iter must be an integer"),
    ("restarts", HUGE, r"^restarts must be an integer in \[0, "),
    ("restarts", -1, r"^restarts must be an integer"),
    ("seed", -1, r"^seed must be an integer >= 0"),
    ("seed", "a", r"^seed must be an integer >= 0"),
):
    HUGE_CASES.append(
        (
            f"initial_configuration-{_name}={_value!r:.20}",
            _regex,
            lambda b, n=_name, x=_value: dmpkit.clik.initial_configuration(
                clik_setup()[2], clik_setup()[1], **{n: x}
            ),
        )
    )


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("regex, call", [pytest.param(r, c, id=i) for i, r, c in HUGE_CASES])
def test_huge_and_odd_values_raise_dmperror(backend, regex, call):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning (overflow) or ComplexWarning either
        try:
            call(backend)
        except dmpkit.DMPError as exc:
            msg = str(exc)
            assert re.search(regex, msg), msg
            assert len(msg) < MAX_MESSAGE_CHARS, f"{len(msg)} characters: {msg[:300]}"
        except BaseException as exc:  # noqa: B036 - PanicException is a BaseException
            pytest.fail(f"{type(exc).__module__}.{type(exc).__name__}: {exc!s:.300}")
        else:
            pytest.fail("no exception")


def test_a_huge_seed_is_a_valid_seed():
    _, ctraj, robot, q0, _, _ = clik_setup()
    q = dmpkit.clik.initial_configuration(robot, ctraj, seed=HUGE)
    np.testing.assert_allclose(q, q0, rtol=0, atol=1e-6)  # the seed pose converges first


def test_track_refuses_a_huge_step_count_before_allocating():
    """steps=10**30 asks for ~10**33 bytes: refused with the size, in a child whose address
    space could not even hold one gigabyte more."""
    out = run_child(
        """
        from test_hardening_python import clik_setup, Y0, G, Q0, QG
        dmp, _, robot, q0, _, _ = clik_setup()
        for steps in (10**30, 10**400):
            try:
                dmpkit.clik.track(robot, q0, dmp.start(Y0, G, Q0, QG), steps=steps)
            except dmpkit.DMPError as exc:
                print(str(exc))
        """,
        memory_bound=True,
    )
    lines = out.strip().splitlines()
    assert len(lines) == 2, out
    for line in lines:
        assert re.match(r"^steps: the result would need \S+e\+\d+ bytes \(", line), line
        assert "more than the memory limit of" in line and len(line) < MAX_MESSAGE_CHARS


def test_track_steps_are_bounded_by_the_memory_limit():
    from dmpkit import clik

    dmp, _, robot, q0, _, _ = clik_setup()
    per_sample = 8 * (clik.TRACK_DOUBLES_PER_JOINT * robot.n_joints + clik.TRACK_DOUBLES_FIXED)
    with dmpkit.memory_limit(11 * per_sample):
        _track_within(clik, dmp, robot, q0, per_sample)


def _track_within(clik, dmp, robot, q0, per_sample):
    res = clik.track(robot, q0, dmp.start(Y0, G, Q0, QG), steps=10, dt=0.01)  # 11 samples: fits
    assert res.q.shape == (11, robot.n_joints)
    with pytest.raises(dmpkit.DMPError, match=rf"^steps: .*\(12 control samples of {per_sample}"):
        clik.track(robot, q0, dmp.start(Y0, G, Q0, QG), steps=11, dt=0.01)
    with pytest.raises(dmpkit.DMPError, match=r"^duration: the result would need"):
        clik.track(robot, q0, dmp.start(Y0, G, Q0, QG), duration=0.12, dt=0.01)


# ==============================================================================================
# echoes of user values are short


def test_show_truncates_and_notes_the_length():
    assert _validate.show(12) == "12" and _validate.show(1e300) == "1e+300"
    assert _validate.show("abc") == "'abc'"
    assert _validate.show(10**400) == "1.000e+400 (an int of about 401 digits)"
    s = _validate.show("x" * 1000)
    assert s.startswith("'xxx") and s.endswith("... (a str of 1000 characters)")
    assert len(s) < MAX_MESSAGE_CHARS
    long_list = _validate.show(list(range(10**6)))
    assert len(long_list) < MAX_MESSAGE_CHARS

    class Loud:
        def __repr__(self):
            return "L" * 10**5

    class Broken:
        def __repr__(self):
            raise RuntimeError("no repr")

    loud = _validate.show(Loud())
    assert loud.endswith("... (100000 characters)") and len(loud) < MAX_MESSAGE_CHARS
    assert _validate.show(Broken()) == "<Broken object>"


def test_a_huge_string_option_gives_a_short_message():
    """A 200 MB string for formulation= must not produce a 200 MB message (nor a copy of it)."""
    out = run_child(
        """
        big = "g" * (200 << 20)
        for call in (
            lambda: dmpkit.PositionDMP(formulation=big),
            lambda: dmpkit.PositionDMP(backend=big),
            lambda: dmpkit.PositionDMP(n_kernels=10**1000),
            lambda: dmpkit.scaling_rotation([1, 0, 0], [0, 1, 0], big),
        ):
            try:
                call()
            except dmpkit.DMPError as exc:
                print(len(str(exc)), str(exc)[:60])
        """,
        memory_bound=True,
    )
    lines = out.strip().splitlines()
    assert len(lines) == 4, out
    for line in lines:
        assert int(line.split()[0]) < MAX_MESSAGE_CHARS, line


# ==============================================================================================
# atomic saves

#: Saves per writer in the concurrency tests: with a truncate-then-write save most concurrent
#: reads see a torn file (observed: four in five), so a hundred saves expose it every time;
#: few enough to take about a second.
SAVES = 100
#: The reader must have looked this many times while the writers ran, or the test proved nothing.
MIN_READS = 20


def _model_pair():
    """Two models of different file sizes (so a mix of the two cannot look like either)."""
    a = dmpkit.PositionDMP(n_kernels=400).fit(T, Y)
    b = dmpkit.PositionDMP(n_kernels=150, formulation="bio").fit(T, Y + 0.1)
    return a, b


_READER = """
import os, sys, time
sys.path.insert(0, {tests!r})
from test_hardening_python import _model_pair
import dmpkit
texts = [dmpkit.dumps(m).encode() for m in _model_pair()]
path, stop = {path!r}, {stop!r}
print("ready", flush=True)
reads = bad = loads = 0
while not os.path.exists(stop):
    with open(path, "rb") as fh:
        data = fh.read()
    reads += 1
    if data not in texts:
        bad += 1
    elif reads % 10 == 0:
        dmpkit.load(path)
        loads += 1
print(reads, bad, loads, flush=True)
"""


def _start_reader(path, stop):
    from pathlib import Path

    code = _READER.format(tests=str(Path(__file__).parent), path=str(path), stop=str(stop))
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
    return proc


@pytest.mark.slow
def test_a_reader_never_sees_a_torn_file(tmp_path):
    a, b = _model_pair()
    path, stop = tmp_path / "model.json", tmp_path / "stop"
    a.save(path)
    reader = _start_reader(path, stop)
    try:
        for i in range(SAVES):
            (b if i % 2 == 0 else a).save(path)
    finally:
        stop.touch()
        out, err = reader.communicate(timeout=CHILD_TIMEOUT_S)
    assert reader.returncode == 0, err
    reads, bad, loads = map(int, out.split())
    assert reads >= MIN_READS and loads > 0, out
    assert bad == 0, f"{bad} of {reads} reads saw a file that is neither model"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.json", "stop"]


@pytest.mark.slow
def test_two_concurrent_writers_leave_one_of_the_two_models(tmp_path):
    path, stop = tmp_path / "model.json", tmp_path / "stop"
    writer = """
        import sys
        from test_hardening_python import _model_pair
        m = _model_pair()[int(sys.argv[1])]
        for _ in range({saves}):
            m.save({path!r})
        """
    from pathlib import Path

    prelude = f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
    code = prelude + textwrap.dedent(writer.format(saves=SAVES, path=str(path)))
    _model_pair()[0].save(path)
    reader = _start_reader(path, stop)
    try:
        writers = [
            subprocess.Popen([sys.executable, "-c", code, str(i)], stderr=subprocess.PIPE)
            for i in (0, 1)
        ]
        for w in writers:
            _, err = w.communicate(timeout=CHILD_TIMEOUT_S)
            assert w.returncode == 0, err
    finally:
        stop.touch()
        out, err = reader.communicate(timeout=CHILD_TIMEOUT_S)
    reads, bad, _ = map(int, out.split())
    assert bad == 0 and reads >= MIN_READS, out
    texts = [dmpkit.dumps(m) for m in _model_pair()]
    assert path.read_text() in texts
    assert dmpkit.load(path).params in [m.params for m in _model_pair()]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.json", "stop"]


def _fail(*args, **kwargs):
    raise OSError(28, "No space left on device (simulated)")


# tempfile.mkstemp failing is what a folder without write permission does (simulated: as root
# the permission bits would not stop the write)
@pytest.mark.parametrize("where", ["tempfile.mkstemp", "os.replace", "os.fsync", "os.chmod"])
def test_a_failed_save_leaves_the_old_file_and_no_temporary_file(tmp_path, monkeypatch, where):
    old, new = _model_pair()
    path = tmp_path / "model.json"
    old.save(path)
    before = path.read_bytes()
    monkeypatch.setattr(where, _fail)
    with pytest.raises(OSError, match="simulated"):
        new.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["model.json"]


def test_a_save_into_a_read_only_folder_leaves_the_old_file(tmp_path):
    old, new = _model_pair()
    path = tmp_path / "model.json"
    old.save(path)
    before = path.read_bytes()
    tmp_path.chmod(0o500)
    try:
        try:
            (tmp_path / "probe").touch()
        except PermissionError:
            pass
        else:
            (tmp_path / "probe").unlink()
            pytest.skip("permission bits are not enforced for this user (root)")
        with pytest.raises(PermissionError):
            new.save(path)
    finally:
        tmp_path.chmod(0o700)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["model.json"]


def test_saving_onto_a_directory_fails_without_a_temporary_file(tmp_path):
    (tmp_path / "model.json").mkdir()
    with pytest.raises(dmpkit.DMPError, match="is a directory, not a regular file"):
        _model_pair()[0].save(tmp_path / "model.json")
    assert [p.name for p in tmp_path.iterdir()] == ["model.json"]
    assert (tmp_path / "model.json").is_dir()


def test_save_writes_a_synced_temporary_file_then_renames_it(tmp_path, monkeypatch):
    import os

    events = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        events.append(("fsync", os.path.isdir(f"/proc/self/fd/{fd}")))
        return real_fsync(fd)

    def replace(src, dst):
        events.append(("replace", os.path.basename(src), os.path.dirname(src)))
        return real_replace(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    _model_pair()[0].save(tmp_path / "model.json")
    assert [e[0] for e in events] == ["fsync", "replace", "fsync"]
    assert events[0][1] is False and events[2][1] is True  # the file, then the folder
    name, folder = events[1][1], events[1][2]
    assert folder == str(tmp_path) and name.startswith(".model.json.") and name.endswith(".tmp")


def test_save_gives_the_permissions_a_plain_open_would(tmp_path):
    import os
    import stat

    old_mask = os.umask(0o027)
    try:
        path = tmp_path / "new.json"
        _model_pair()[0].save(path)
        assert stat.S_IMODE(path.stat().st_mode) == 0o640  # 0o666 & ~0o027, not mkstemp's 0o600
    finally:
        os.umask(old_mask)
    path.chmod(0o604)
    _model_pair()[1].save(path)  # an existing file keeps its mode, as open(path, "w") would
    assert stat.S_IMODE(path.stat().st_mode) == 0o604


def test_save_through_a_symbolic_link_replaces_the_file_it_points_to(tmp_path):
    a, b = _model_pair()
    real = tmp_path / "real.json"
    a.save(real)
    link = tmp_path / "link.json"
    link.symlink_to(real)
    b.save(link)
    assert link.is_symlink() and real.read_text() == dmpkit.dumps(b)


def test_save_and_load_refuse_a_path_that_is_not_one(tmp_path):
    with pytest.raises(dmpkit.DMPError, match=r"^path: expected a str or os.PathLike, got int"):
        _model_pair()[0].save(HUGE)
    with pytest.raises(dmpkit.DMPError, match=r"^path: expected a str or os.PathLike") as info:
        dmpkit.load(HUGE)
    assert len(str(info.value)) < MAX_MESSAGE_CHARS


# ==============================================================================================
# bounded, UTF-8-checked loads


def test_load_reads_at_most_the_limit_from_an_endless_device():
    """/dev/zero never ends: with the limit lowered to 1 MiB the read stops after 1 MiB + 1
    bytes, in a child that could not hold the gigabytes an unbounded read would take."""
    import os

    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero on this platform")
    out = run_child(
        """
        dmpkit._constants.MAX_MODEL_FILE_BYTES = 1 << 20
        try:
            dmpkit.load("/dev/zero")
        except dmpkit.DMPError as exc:
            print(exc)
        """,
        memory_bound=True,
    )
    assert "more than 1048576 bytes" in out and "largest model file accepted (1048576 bytes" in out


def test_a_huge_regular_file_is_refused_from_its_size_without_reading(tmp_path):
    from dmpkit._constants import MAX_MODEL_FILE_BYTES

    path = tmp_path / "huge.json"
    with open(path, "wb") as fh:
        fh.truncate(MAX_MODEL_FILE_BYTES + 1)  # sparse: no disk used
    out = run_child(
        f"""
        try:
            dmpkit.load({str(path)!r})
        except dmpkit.DMPError as exc:
            print(exc)
        """,
        memory_bound=True,  # reading it would need more than the child may allocate
    )
    assert f"{MAX_MODEL_FILE_BYTES + 1} bytes, more than the largest model file accepted" in out


def test_the_size_limit_is_read_at_call_time(tmp_path, monkeypatch):
    from dmpkit import _constants

    text = dmpkit.dumps(fitted("position", "rust"))
    path = tmp_path / "m.json"
    path.write_bytes(text.encode())
    monkeypatch.setattr(_constants, "MAX_MODEL_FILE_BYTES", len(text))
    assert dmpkit.load(path).fitted  # exactly at the limit: accepted
    assert dmpkit.loads(text).fitted
    monkeypatch.setattr(_constants, "MAX_MODEL_FILE_BYTES", len(text) - 1)
    with pytest.raises(dmpkit.DMPError, match=rf"{len(text)} bytes, more than the largest"):
        dmpkit.load(path)
    with pytest.raises(dmpkit.DMPError, match=rf"{len(text)} characters, more than the largest"):
        dmpkit.loads(text)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_utf8_byte_order_mark_is_accepted(tmp_path, backend):
    m = fitted("cartesian", backend)
    text = dmpkit.dumps(m)
    path = tmp_path / "bom.json"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    expected = m.rollout(Y0, G, Q0, QG, 0.01).pos
    for back in (dmpkit.load(path, backend=backend), dmpkit.loads("\ufeff" + text, backend)):
        np.testing.assert_array_equal(back.rollout(Y0, G, Q0, QG, 0.01).pos, expected)


def test_a_file_that_is_not_utf8_is_a_clear_error(tmp_path):
    text = dmpkit.dumps(fitted("position", "rust")).encode()
    path = tmp_path / "latin1.json"
    path.write_bytes(text[:50] + b"\xe9" + text[50:])
    with pytest.raises(
        dmpkit.DMPError, match=r"is not a text file / not UTF-8 \(invalid byte at offset 50\)"
    ):
        dmpkit.load(path)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_lone_surrogate_in_the_text_is_a_dmperror(backend):
    text = dmpkit.dumps(fitted("position", "rust"))
    bad = text.replace('"global"', '"glob\ud800al"')
    assert bad != text
    with pytest.raises(dmpkit.DMPError, match=r"^model text: a lone surrogate '\\ud800' at index"):
        dmpkit.loads(bad, backend)


# ==============================================================================================
# transactional fits


def _with_z_ratio(ratio):
    """The conftest demo with its goal moved so that |Δ_z| = ratio·||Δ|| (Δ = g_d - y0_d)."""
    y = Y.copy()
    dxy = np.linalg.norm((G - Y0)[:2])
    y[-1, 2] = Y[0, 2] + ratio * dxy / np.sqrt(1.0 - ratio**2)
    return y


def _orientation_with_z_ratio(ratio):
    """An orientation demo whose initial error e_Q,0,d has |z| = ratio·||e_Q,0,d||."""
    from helpers import BUMP, MJ, qexp, qmul

    e0 = np.array([0.6, -0.5, 0.0])
    e0[2] = ratio * np.linalg.norm(e0[:2]) / np.sqrt(1.0 - ratio**2)
    e = (1 - MJ)[:, None] * e0 + 0.1 * BUMP[:, None] * np.array([1.0, 1.0, 1.0])
    return qmul(qexp(-e / 2), QG)


#: ``original`` warns below ORIGINAL_WARN_REL (1e-2) and refuses below ORIGINAL_REFUSE_REL
#: (1e-6): these ratios sit well inside each band.
WARN_RATIO, REFUSE_RATIO = 1e-3, 1e-8

REFITS = {
    "position": (
        lambda b: P(b, formulation="original"),
        lambda m, r: m.fit(T, _with_z_ratio(r)),
        lambda m: m.weights,
    ),
    "orientation": (
        lambda b: O(b, formulation="original"),
        lambda m, r: m.fit(T, _orientation_with_z_ratio(r)),
        lambda m: m.weights,
    ),
    "cartesian": (
        lambda b: C(b, formulation="original"),
        lambda m, r: m.fit(T, _with_z_ratio(r), Q),
        lambda m: np.hstack([m.weights, m.orientation_weights]),
    ),
}


def _state(m):
    return m.fitted, dmpkit.dumps(m)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kind", list(REFITS))
@pytest.mark.parametrize("first", ["fitted", "unfitted"])
def test_a_fit_that_warns_under_simplefilter_error_leaves_the_model_unchanged(backend, kind, first):
    make, refit, weights = REFITS[kind]
    m = make(backend)
    if first == "fitted":
        refit(m, 0.5)  # demo A: well separated, no warning
        w_a = weights(m)
    before = _state(m)
    with warnings.catch_warnings():
        warnings.simplefilter("error", dmpkit.DMPWarning)
        with pytest.raises(dmpkit.DMPWarning, match="original"):
            refit(m, WARN_RATIO)  # demo B
    assert _state(m) == before
    if first == "fitted":
        np.testing.assert_array_equal(weights(m), w_a)
    # without the filter the same demo is learnt, and the warning points at the caller
    with pytest.warns(dmpkit.DMPWarning) as record:
        refit(m, WARN_RATIO)
    assert m.fitted and _state(m) != before
    assert record[0].filename == __file__


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kind", list(REFITS))
def test_a_refused_fit_leaves_a_fitted_model_unchanged(backend, kind):
    make, refit, weights = REFITS[kind]
    m = make(backend)
    refit(m, 0.5)
    before, w_a = _state(m), weights(m)
    with pytest.raises(dmpkit.DMPError, match="coordinate z"):
        refit(m, REFUSE_RATIO)
    assert _state(m) == before
    np.testing.assert_array_equal(weights(m), w_a)
    too_short = {"position": (Y[:2],), "orientation": (Q[:2],), "cartesian": (Y[:2], Q[:2])}
    with pytest.raises(dmpkit.DMPError, match="at least 3 samples"):  # refused before the engine
        m.fit(T[:2], *too_short[kind])
    assert _state(m) == before


# ==============================================================================================
# copy, deepcopy and pickle


class MyPosition(dmpkit.PositionDMP):
    """A user subclass: copies and pickles must stay this class."""

    def reach(self):
        return self.rollout(Y0, G, 0.01)


class MyOrientation(dmpkit.OrientationDMP):
    pass


class MyCartesian(dmpkit.CartesianDMP):
    def __init__(self, label, **kw):  # a different signature: never called on restore
        super().__init__(**kw)
        self.label = label


def _user_models(backend, fit):
    out = [
        MyPosition(n_kernels=N_KERNELS, backend=backend),
        MyOrientation(n_kernels=N_KERNELS, backend=backend),
        MyCartesian("pose", n_kernels=N_KERNELS, backend=backend),
        dmpkit.PositionDMP(n_kernels=N_KERNELS, backend=backend),
    ]
    if fit:
        out[0].fit(T, Y)
        out[1].fit(T, Q)
        out[2].fit(T, Y, Q)
        out[3].fit(T, Y)
    for m in out[:2] + out[3:]:
        m.label = "reach"
    for m in out:
        m.notes = {"trials": [1, 2]}
    return out


def _rollout(m):
    if isinstance(m, dmpkit.OrientationDMP):
        tr = m.rollout(Q0, QG, 0.01)
        return np.hstack([tr.quat, tr.omega, tr.omega_dot])
    if isinstance(m, dmpkit.CartesianDMP):
        tr = m.rollout(Y0, G, Q0, QG, 0.01)
        return np.hstack([tr.pos, tr.vel, tr.quat, tr.omega])
    tr = m.rollout(Y0, G, 0.01)
    return np.hstack([tr.pos, tr.vel, tr.acc])


COPIES = {
    "copy": __import__("copy").copy,
    "deepcopy": __import__("copy").deepcopy,
    "pickle": lambda m: __import__("pickle").loads(__import__("pickle").dumps(m)),
}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("how", list(COPIES))
@pytest.mark.parametrize("fit", [True, False], ids=["fitted", "unfitted"])
def test_copies_keep_the_class_the_attributes_and_the_rollouts(backend, how, fit):
    for m in _user_models(backend, fit):
        c = COPIES[how](m)
        assert type(c) is type(m) and c is not m
        assert c.label == m.label and c.notes == m.notes
        assert c.params == m.params and c.backend == backend and c.fitted == fit
        assert c._engine is not m._engine  # an independent model, rebuilt from the document
        assert (c.notes is m.notes) == (how == "copy")  # shallow copy shares, the others not
        if fit:
            np.testing.assert_array_equal(_rollout(c), _rollout(m))
            assert dmpkit.dumps(c) == dmpkit.dumps(m)
        else:
            with pytest.raises(dmpkit.DMPError, match="not fitted"):
                _rollout(c)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_copy_is_independent_of_its_original(backend):
    m = _user_models(backend, True)[0]
    c = __import__("copy").deepcopy(m)
    c.fit(T, Y + 0.2)
    c.label = "other"
    assert m.label == "reach"
    np.testing.assert_array_equal(_rollout(m), _rollout(_user_models(backend, True)[0]))
    assert isinstance(c.reach(), dmpkit.PositionTrajectory)


class _OldPickle:
    """Pickles the way earlier versions did: ``_restore(text, backend)``."""

    def __init__(self, text, backend):
        self.args = (text, backend)

    def __reduce__(self):
        from dmpkit.persist import _restore

        return (_restore, self.args)


@pytest.mark.parametrize("backend", BACKENDS)
def test_pickles_of_earlier_versions_still_load(backend):
    import pickle

    m = fitted("position", backend)
    back = pickle.loads(pickle.dumps(_OldPickle(dmpkit.dumps(m), backend)))
    assert type(back) is dmpkit.PositionDMP
    np.testing.assert_array_equal(_rollout(back), _rollout(m))


def test_restoring_into_an_unrelated_class_is_refused():
    from dmpkit.persist import _restore

    text = dmpkit.dumps(fitted("position", "rust"))
    with pytest.raises(dmpkit.DMPError, match="holds a PositionDMP, which cannot be restored as"):
        _restore(dmpkit.OrientationDMP, text, "rust")
