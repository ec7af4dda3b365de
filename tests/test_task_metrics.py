"""Task metrics (dmpkit.metrics: tilt, spill, stroke gap, early burst, reach, Wilson interval) on
hand-made motions whose answers are known in closed form, plus the paper's own scenarios where a
metric serves a claim of Koutras & Doulgeri (RO-MAN 2020)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dmpkit
from dmpkit import metrics

# Closed-form geometry (rotations of unit vectors, distances, sums) in float64: round-off only
# (observed below 1e-15).
ROUND_OFF = 1e-12
# Textbook Wilson intervals are printed to 4 decimals.
TEXTBOOK = 1e-4
# Linear interpolation of a smooth curve between samples h apart errs by about h^2 |p''| / 8
# (here h = 0.0075 in the curve parameter, |p''| <= 8: 6e-5); observed 2e-5.
INTERPOLATION_TOL = 1e-4


def _about(axis, angles):
    """Quaternions (T, 4) ``w, x, y, z`` turning by each of ``angles`` about the unit ``axis``."""
    n = np.asarray(axis, float) / np.linalg.norm(axis)
    a = np.atleast_1d(np.asarray(angles, float))
    return np.concatenate([np.cos(a / 2)[:, None], np.sin(a / 2)[:, None] * n], axis=1)


# -- tool_tilt / transport_tilt --------------------------------------------------------------


def test_tool_tilt_is_the_rotation_angle_away_from_up():
    angles = np.linspace(0.0, np.pi, 37)
    # turning about x or y (perpendicular to up) tilts the z axis by the turn itself
    for axis in ([1, 0, 0], [0, 1, 0], [1, -1, 0]):
        np.testing.assert_allclose(
            metrics.tool_tilt(_about(axis, angles)), angles, rtol=0, atol=ROUND_OFF
        )
    # turning about up itself never tilts
    assert np.max(metrics.tool_tilt(_about([0, 0, 1], angles))) < ROUND_OFF


def test_tool_tilt_ignores_quaternion_sign_and_vector_lengths():
    q = _about([1, 2, 0.5], np.linspace(0.1, 3.0, 20))
    base = metrics.tool_tilt(q, axis=(0, 1, 0), up=(0, 0, 1))
    np.testing.assert_allclose(metrics.tool_tilt(-q, axis=(0, 5, 0), up=(0, 0, 0.1)), base)
    # an upside-down up inverts the angle
    np.testing.assert_allclose(
        metrics.tool_tilt(q, axis=(0, 1, 0), up=(0, 0, -1)), np.pi - base, atol=ROUND_OFF
    )


def test_tool_tilt_about_a_tool_axis_other_than_z():
    # the bottle's axis is the tool y axis (the pouring scenario): horizontal when the tool is
    # not turned, up after a quarter turn about x, upside down after the opposite one
    tilt = metrics.tool_tilt(_about([1, 0, 0], [0.0, np.pi / 2, -np.pi / 2]), axis=(0, 1, 0))
    np.testing.assert_allclose(tilt, [np.pi / 2, 0.0, np.pi], rtol=0, atol=ROUND_OFF)


def _carry(n=101):
    """A tool carried along x from 1 m to the goal at the origin, tilting linearly to 90 deg."""
    x = np.linspace(1.0, 0.0, n)
    pos = np.stack([x, np.zeros(n), np.zeros(n)], axis=1)
    tilt = np.linspace(0.0, np.pi / 2, n)
    return pos, _about([0, 1, 0], tilt), tilt


def test_transport_tilt_takes_the_largest_tilt_outside_the_goal_ball():
    pos, quat, tilt = _carry()
    res = metrics.transport_tilt(pos, quat, goal=[0, 0, 0], distance=0.25)
    # samples at x > 0.25 m are in transport: x_k = 1 - k / 100, so k < 75
    np.testing.assert_array_equal(res.transport, np.arange(101) < 75)
    np.testing.assert_allclose(res.tilt, tilt, atol=ROUND_OFF)
    assert res.max_index == 74
    assert res.max_tilt == pytest.approx(tilt[74], abs=ROUND_OFF)
    # the default band is the 10 cm ball
    assert metrics.transport_tilt(pos, quat, [0, 0, 0]).max_index == 89


def test_transport_tilt_without_transport_is_nan_and_results_are_read_only():
    pos, quat, _ = _carry()
    res = metrics.transport_tilt(pos * 0.01, quat, [0, 0, 0], distance=0.1)
    assert math.isnan(res.max_tilt) and res.max_index is None and not res.transport.any()
    with pytest.raises(ValueError):
        res.tilt[0] = 1.0


# -- spill -----------------------------------------------------------------------------------

# A bottle held at its bottom (the tool point) with its mouth 20 cm up its axis (tool z).
MOUTH = (0.0, 0.0, 0.2)
CUP_RADIUS = 0.04


def _pour(n=91, final_deg=90.0):
    """Tool fixed at the origin, the bottle turning about x from upright to ``final_deg``: the
    mouth swings to ``(0, -0.2 sin a, 0.2 cos a)``."""
    a = np.radians(np.linspace(0.0, final_deg, n))
    return np.zeros((n, 3)), _about([1, 0, 0], a), a


def test_a_bottle_tilted_to_90_degrees_over_the_cup_does_not_spill():
    pos, quat, _ = _pour()
    cup = [0.0, -0.2, -0.3]  # below the mouth's final position; its height does not matter
    rep = metrics.spill(pos, quat, cup, CUP_RADIUS, MOUTH)
    assert rep.flow_samples > 0 and not rep.spilled
    assert rep.spill_samples == 0 and rep.first_spill_index is None
    assert rep.max_tilt == pytest.approx(np.pi / 2, abs=ROUND_OFF)


def test_the_same_tilt_outside_the_cup_spills():
    pos, quat, _ = _pour()
    cup = [0.0, -0.2 + 1.5 * CUP_RADIUS, 0.0]
    # tilts 0, 1, ..., 90 degrees (the critical angle between two of them, clear of round-off):
    # it flows from 75 degrees on (samples 75..90), and every flowing sample has its mouth within
    # 0.2 (1 - sin 75 deg) = 7 mm of y = -0.2, 6 cm from the cup's centre
    rep = metrics.spill(pos, quat, cup, CUP_RADIUS, MOUTH, critical=np.radians(74.5))
    assert rep.spilled and rep.flow_samples == 16 and rep.spill_samples == 16
    assert rep.first_spill_index == 75
    assert rep.critical == np.radians(74.5)
    default = metrics.spill(pos, quat, cup, CUP_RADIUS, MOUTH)
    assert default.spilled and default.spill_samples == default.flow_samples
    assert default.critical == metrics.CRITICAL_TILT


def test_an_upright_bottle_never_spills_wherever_it_goes():
    n = 200
    pos = np.stack([np.linspace(-1, 1, n), np.sin(np.linspace(0, 6, n)), np.zeros(n)], axis=1)
    quat = _about([0, 0, 1], np.linspace(0, 4 * np.pi, n))  # spinning about up: still upright
    for report in metrics.spill_at_angles(pos, quat, [5, 5, 0], CUP_RADIUS, MOUTH).values():
        assert report.flow_samples == 0 and not report.spilled


def test_spill_flows_only_beyond_the_critical_angle_and_measures_horizontally():
    pos, quat, _ = _pour()
    far = [1.0, 1.0, 0.0]
    reports = metrics.spill_at_angles(pos, quat, far, CUP_RADIUS, MOUTH, angles_deg=(30.5, 60.5))
    assert list(reports) == [30.5, 60.5]
    assert reports[30.5].spill_samples == 60  # 31..90 degrees
    assert reports[60.5].spill_samples == 30  # 61..90 degrees
    # the default angles, the same as spill() at each
    for deg, rep in metrics.spill_at_angles(pos, quat, far, CUP_RADIUS, MOUTH).items():
        assert rep == metrics.spill(pos, quat, far, CUP_RADIUS, MOUTH, critical=np.radians(deg))
    assert tuple(metrics.spill_at_angles(pos, quat, far, CUP_RADIUS, MOUTH)) == (60, 75, 90)
    # a different up: with up = -y the 90 degree turn about x brings the axis to "up"
    # (tilt 90 - a at sample a: it flows at samples 0..15)
    rep = metrics.spill(pos, quat, far, CUP_RADIUS, MOUTH, critical=np.radians(74.5), up=(0, -1, 0))
    assert rep.flow_samples == 16 and rep.max_tilt == pytest.approx(np.pi / 2, abs=ROUND_OFF)


def test_the_pouring_scenario_spills_with_bio_and_not_with_global():
    # Section VI: the global execution pours into the cup, bio's carries the bottle tipped over.
    # The cup is placed under the mouth at the end of the global execution.
    from dmpkit import scenarios

    sc = scenarios.SCENARIOS["pouring"]
    demo = scenarios.load_demo("pouring")
    axis = np.eye(3)[sc.tool_axis]
    mouth = 0.1 * axis
    ex = {}
    for f in ("global", "bio"):
        _, ex[f], _ = scenarios._execute(sc, demo, f)
    end = ex["global"]
    r = dmpkit.quaternion.quat_to_rotation(end.quat[-1])
    cup = end.pos[-1] + r @ mouth
    out = {
        f: metrics.spill_at_angles(e.pos, e.quat, cup, CUP_RADIUS, mouth, axis)
        for f, e in ex.items()
    }
    assert all(rep.flow_samples > 0 and not rep.spilled for rep in out["global"].values())
    # bio spills a nearly full and a well-filled bottle (critical tilts 60 and 75 degrees): it
    # tilts the bottle to 82 degrees while still carrying it, short of the 90 a half-full one
    # needs (the demonstration carries it upright, at its start's 4 degrees)
    assert out["bio"][60].spilled and out["bio"][75].spilled
    # and bio tips the bottle while carrying it, global hardly does
    tilt = {f: metrics.transport_tilt(e.pos, e.quat, sc.goal, axis).max_tilt for f, e in ex.items()}
    assert tilt["global"] < np.radians(30) < np.radians(60) < tilt["bio"]


# -- stroke_gap ------------------------------------------------------------------------------


def _node(n=301):
    """The nodal cubic ``(u^2 - 1, u (u^2 - 1))``, u in [-1.5, 1.5]: it crosses itself at the
    origin at u = -1 and u = 1, the samples 50 and 250 of 301."""
    u = np.linspace(-1.5, 1.5, n)
    return np.stack([u * u - 1, u * (u * u - 1)], axis=1)


def test_an_exact_reproduction_has_the_demonstrations_gap():
    d = _node()
    g = metrics.stroke_gap(d, d)
    assert (g.i, g.j) == (50, 250)
    assert g.demo_gap < ROUND_OFF and g.exec_gap == g.demo_gap
    assert g.opening == 0.0 and g.relative == 0.0
    assert g.scale == pytest.approx(np.sum(np.linalg.norm(np.diff(d, axis=0), axis=1)))
    # moved and turned (in 3-D): the same gap
    d3 = np.concatenate([d, np.zeros((d.shape[0], 1))], axis=1)
    c, s = np.cos(0.7), np.sin(0.7)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    g3 = metrics.stroke_gap(d3, d3 @ rot.T + [0.3, -0.2, 0.5])
    assert (g3.i, g3.j) == (50, 250) and abs(g3.opening) < ROUND_OFF


def test_a_loop_opened_by_a_known_amount_gives_that_amount():
    d = _node()
    delta = 0.03
    # shift the samples after the loop's middle (u = 0, sample 150) by delta along x: smoothly,
    # between samples 100 and 200, so sample 50 stays put and sample 250 moves by delta
    k = np.arange(d.shape[0])
    w = np.clip((k - 100) / 100, 0.0, 1.0)
    e = d + np.outer(3 * w**2 - 2 * w**3, [delta, 0.0])
    g = metrics.stroke_gap(d, e)
    assert (g.i, g.j) == (50, 250)
    assert g.exec_gap == pytest.approx(delta, abs=ROUND_OFF)
    assert g.opening == pytest.approx(delta, abs=ROUND_OFF)
    assert g.relative == pytest.approx(delta / g.scale, abs=ROUND_OFF)


def test_an_execution_with_other_sample_counts_is_read_at_the_same_phase():
    d = _node()
    # the same curve at 601 samples: the phase of demo samples 50, 250 are samples 100, 500
    assert metrics.stroke_gap(d, _node(601)).exec_gap < ROUND_OFF
    # at 401 samples they fall between samples (66.67, 333.33): interpolated on the curve
    assert metrics.stroke_gap(d, _node(401)).exec_gap < INTERPOLATION_TOL
    # a straight line is interpolated exactly: e(k) = k / 300 along x, gap (250 - 50) / 300
    line = np.stack([np.linspace(0, 1, 77), np.zeros(77)], axis=1)
    assert metrics.stroke_gap(d, line).exec_gap == pytest.approx(200 / 300, abs=ROUND_OFF)


def test_a_pen_at_rest_is_not_a_return():
    # 150 more samples at the end point: a tenth of the samples then cover no distance, but the
    # separation is measured along the path and the crossing is still found
    d = _node()
    d = np.concatenate([d, np.repeat(d[-1:], 150, axis=0)])
    g = metrics.stroke_gap(d, d)
    assert (g.i, g.j) == (50, 250)


def test_the_r_on_the_wall_is_left_open_by_bio():
    # Section VI: bio writes the "R" with an unconnected line where the bowl meets the stem;
    # global closes it like the demonstration (up to its scale s_g).
    from dmpkit import scenarios

    sc = scenarios.SCENARIOS["planar_r"]
    demo = scenarios.load_demo("planar_r")
    gap, train = {}, {}
    for f in ("global", "bio"):
        _, ex, rep = scenarios._execute(sc, demo, f)
        gap[f] = metrics.stroke_gap(demo.pos, ex.pos)
        train[f] = float(np.max(np.linalg.norm(rep.pos - demo.pos, axis=1)))
    s_g = np.linalg.norm(sc.goal - sc.start) / np.linalg.norm(demo.pos[-1] - demo.pos[0])
    # global's gap is the demonstration's scaled by s_g, up to the training error (the
    # reproduction's two points are each within it of the demo's; observed 1.7 mm)
    assert abs(gap["global"].exec_gap - s_g * gap["global"].demo_gap) <= 2 * s_g * train["global"]
    assert gap["bio"].opening > 2 * gap["global"].opening > 0
    assert gap["bio"].relative > 0.03


# -- early_burst -----------------------------------------------------------------------------


def _bell(t, duration):
    """Minimum-jerk speed profile over ``duration`` (peak 1.875 / duration at the middle)."""
    u = t / duration
    return 30 * u**2 * (1 - u) ** 2 / duration


def test_a_bell_profile_peaks_at_the_end_of_the_early_window():
    t = np.linspace(0.0, 2.0, 2001)
    v = _bell(t, 2.0)[:, None]
    b = metrics.early_burst(t, v)  # window 0.2 * 2 s = 0.4 s, its end a sample (400)
    assert b.index == 400 and b.time == pytest.approx(0.4, abs=ROUND_OFF)
    assert b.peak == pytest.approx(_bell(0.4, 2.0), rel=ROUND_OFF)
    # minimum jerk at 20 %: 30 * 0.04 * 0.64 / 1.875
    assert b.ratio == pytest.approx(0.4096, rel=ROUND_OFF)
    # shifted time stamps and a 3-D velocity along any direction: the same
    direction = np.array([2.0, -1.0, 0.5]) / np.linalg.norm([2.0, -1.0, 0.5])
    b3 = metrics.early_burst(t + 10.0, v * direction, fraction=0.2)
    assert b3.index == 400 and b3.ratio == pytest.approx(b.ratio, rel=ROUND_OFF)


def test_a_spike_at_five_percent_is_the_early_peak():
    t = np.linspace(0.0, 2.0, 2001)
    bell = _bell(t, 2.0)
    # at 5 % of 2 s, 0.8 of the bell's peak (0.9375)
    spike = 0.75 * np.exp(-0.5 * ((t - 0.1) / 0.005) ** 2)
    b = metrics.early_burst(t, (bell + spike)[:, None])
    assert b.index == 100 and b.time == pytest.approx(0.1, abs=ROUND_OFF)
    assert b.peak == pytest.approx(0.75 + _bell(0.1, 2.0), rel=ROUND_OFF)
    assert b.ratio == pytest.approx((0.75 + _bell(0.1, 2.0)) / 0.9375, rel=ROUND_OFF)
    # a spike above the bell's peak is the whole motion's peak: ratio 1
    assert metrics.early_burst(t, (bell + 2 * spike)[:, None]).ratio == 1.0
    # and a spike outside the window is ignored
    late = 1.5 * np.exp(-0.5 * ((t - 0.6) / 0.005) ** 2)
    assert metrics.early_burst(t, (bell + late)[:, None]).index == 400


def test_a_motion_at_rest_has_no_ratio():
    b = metrics.early_burst(np.linspace(0, 1, 11), np.zeros((11, 2)))
    assert b.peak == 0.0 and b.index == 0 and math.isnan(b.ratio)


def test_bio_bursts_early_in_free_space():
    # Section III: bio's velocity peaks early, where the demonstration still accelerates.
    from dmpkit import scenarios

    sc = scenarios.SCENARIOS["free"]
    demo = scenarios.load_demo("free")
    demo_burst = metrics.early_burst(demo.t, np.gradient(demo.pos, demo.t, axis=0))
    _, ex, _ = scenarios._execute(sc, demo, "bio")
    bio = metrics.early_burst(ex.t, ex.vel)
    assert demo_burst.ratio < 0.5 and bio.ratio == 1.0
    assert bio.time < 0.2 * (ex.t[-1] - ex.t[0]) * 0.9  # inside the window, not at its end


# -- reach_violations ------------------------------------------------------------------------


def test_reach_violations_counts_samples_outside_the_shell():
    base = np.array([0.1, -0.2, 0.3])
    radii = np.array([0.0, 0.1, 0.2, 0.5, 0.8, 0.81, 1.2])
    d = np.array([1.0, 2.0, -2.0]) / 3.0
    pos = base + radii[:, None] * d
    assert metrics.reach_violations(pos, base, 0.2, 0.8) == 4  # 0, 0.1 inside; 0.81, 1.2 beyond
    assert metrics.reach_violations(pos, base, 0.0, 1.2) == 0  # the bounds are in the shell
    assert isinstance(metrics.reach_violations(pos, base, 0.0, 1.0), int)


# -- wilson_interval -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("k", "n", "lower", "upper"),
    [(0, 10, 0.0, 0.2775), (5, 10, 0.2366, 0.7634), (1, 10, 0.0179, 0.4042), (10, 10, 0.7225, 1.0)],
)
def test_wilson_interval_textbook_values(k, n, lower, upper):
    lo, hi = metrics.wilson_interval(k, n)
    assert lo == pytest.approx(lower, abs=TEXTBOOK) and hi == pytest.approx(upper, abs=TEXTBOOK)


def test_wilson_interval_edges_include_zero_and_one():
    for n in (1, 3, 50, 10**6):
        assert metrics.wilson_interval(0, n)[0] == 0.0
        assert metrics.wilson_interval(n, n)[1] == 1.0
        for k in (0, n // 3, n):
            lo, hi = metrics.wilson_interval(k, n, confidence=0.99)
            assert 0.0 <= lo <= k / n <= hi <= 1.0
    # more confidence, a wider interval
    lo95, hi95 = metrics.wilson_interval(7, 20)
    lo99, hi99 = metrics.wilson_interval(7, 20, 0.99)
    assert lo99 < lo95 and hi99 > hi95
    assert metrics.wilson_interval(np.int64(3), np.int64(9)) == metrics.wilson_interval(3, 9)


def test_wilson_interval_agrees_with_scipy():
    stats = pytest.importorskip("scipy.stats")
    for n in (1, 2, 7, 20, 137):
        for k in sorted({0, 1, n // 2, n - 1, n}):
            for conf in (0.8, 0.95, 0.999):
                want = stats.binomtest(k, n).proportion_ci(confidence_level=conf, method="wilson")
                got = metrics.wilson_interval(k, n, conf)
                np.testing.assert_allclose(got, (want.low, want.high), rtol=0, atol=ROUND_OFF)


# -- input checking --------------------------------------------------------------------------

_POS = np.zeros((5, 3))
_QUAT = np.tile([1.0, 0, 0, 0], (5, 1))
_T = np.linspace(0, 1, 5)
_SPILL_ARGS = (_POS, _QUAT, [0, 0, 0], 0.1, MOUTH)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: metrics.tool_tilt(np.zeros((0, 4))), "at least one sample"),
        (lambda: metrics.tool_tilt(np.ones(4)), r"expected shape \(T, 4\)"),
        (lambda: metrics.tool_tilt(_QUAT, axis=(0, 0, 0)), "axis: a direction must be non-zero"),
        (lambda: metrics.tool_tilt(_QUAT, up=(0, np.nan, 1)), "up: contains NaN"),
        (lambda: metrics.tool_tilt(np.zeros((5, 4))), "quaternion norm"),
        (lambda: metrics.transport_tilt(_POS, _QUAT[:4], [0, 0, 0]), "expected 5 rows"),
        (lambda: metrics.transport_tilt(_POS, _QUAT, [0, 0]), r"goal: expected shape \(3,\)"),
        (lambda: metrics.transport_tilt(_POS, _QUAT, [0, 0, 0], distance=0), "distance must"),
        (lambda: metrics.transport_tilt(_POS, _QUAT, [0, 0, 0], distance=-1), "> 0"),
        (lambda: metrics.spill(_POS, _QUAT, [0, 0, 0], 0.0, MOUTH), "cup_radius must"),
        (lambda: metrics.spill(_POS, _QUAT, [0, 0, 0], math.inf, MOUTH), "cup_radius must"),
        (lambda: metrics.spill(_POS, _QUAT, [0, 0, 0], 0.1, MOUTH, critical=75), r"\(0, pi\)"),
        (lambda: metrics.spill(_POS + np.inf, _QUAT, [0, 0, 0], 0.1, MOUTH), "pos: contains"),
        (lambda: metrics.spill(_POS, _QUAT, [0, 0, 0], 0.1, (0, 0.2)), "mouth_offset"),
        (
            lambda: metrics.spill_at_angles(_POS, _QUAT, [0, 0, 0], 0.1, MOUTH, angles_deg=()),
            "non-empty",
        ),
        (
            lambda: metrics.spill_at_angles(
                _POS, _QUAT, [0, 0, 0], 0.1, MOUTH, angles_deg=(60, 180)
            ),
            r"angles_deg\[1\] must be in \(0, 180\)",
        ),
        (lambda: metrics.stroke_gap(_node(), _node()[:, :1]), r"expected shape \(T, 2\)"),
        (lambda: metrics.stroke_gap(np.ones(5), np.ones(5)), r"shape \(T, D\)"),
        (lambda: metrics.stroke_gap(_node()[:1], _node()), "at least 2 samples"),
        (lambda: metrics.stroke_gap(np.zeros((9, 2)), _node()), "does not move"),
        (lambda: metrics.stroke_gap(_node(), _node(), min_separation=1.0), r"in \(0, 1\)"),
        (lambda: metrics.early_burst(_T, np.zeros((4, 3))), "expected 5 rows"),
        (lambda: metrics.early_burst(_T[::-1], np.zeros((5, 3))), "strictly increasing"),
        (lambda: metrics.early_burst(_T, np.zeros((5, 3)), fraction=0.0), "fraction must"),
        (lambda: metrics.early_burst(_T, np.zeros(5)), r"\[:, None\]"),
        (lambda: metrics.reach_violations(_POS, [0, 0, 0], -0.1, 1.0), "r_min must"),
        (lambda: metrics.reach_violations(_POS, [0, 0, 0], 1.0, 0.5), "r_max must"),
        (lambda: metrics.wilson_interval(0, 0), "n must be an integer >= 1"),
        (lambda: metrics.wilson_interval(0, 10.0), "n must be an integer >= 1"),
        (lambda: metrics.wilson_interval(11, 10), r"successes must be an integer in \[0, 10\]"),
        (lambda: metrics.wilson_interval(-1, 10), "successes must"),
        (lambda: metrics.wilson_interval(2.0, 10), "successes must be an integer"),
        (lambda: metrics.wilson_interval(True, 10), "successes must be an integer"),
        (lambda: metrics.wilson_interval(5, 10, confidence=95), r"confidence must .* \(0, 1\)"),
    ],
)
def test_bad_inputs_raise_dmperror(call, match):
    with pytest.raises(dmpkit.DMPError, match=match):
        call()


def test_the_defaults_are_the_module_constants():
    assert metrics.CRITICAL_TILT == pytest.approx(np.radians(75))
    assert metrics.SPILL_ANGLES_DEG == (60, 75, 90)
    assert metrics.TRANSPORT_DISTANCE == 0.10
    assert metrics.MIN_SEPARATION == 0.10 and metrics.EARLY_FRACTION == 0.2
    assert metrics.WILSON_CONFIDENCE == 0.95
