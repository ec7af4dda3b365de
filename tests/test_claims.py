"""The claim table: every claim gets a verdict computed from its numbers, the verdict follows
the numbers (changing a number changes it), and the extra measurements behind the claims are
right on cases with known answers."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

import dmpkit
from dmpkit import scenarios as sc
from dmpkit.study import claims as cl
from dmpkit.study import evidence as ev

VERDICTS = (cl.SHOWN, cl.NOT_SHOWN, cl.CONTRADICTED)
#: Angle (rad) from the goal orientation at the nominal end of an execution: the DMP's spring
#: has not fully settled when the phase is at 1 % (about 0.06 rad left on the free reach).
END_ANGLE = 0.1


@pytest.fixture(scope="module")
def evidence():
    results = {
        name: {f: sc.run(s, f, clik=False) for f in ("original", "bio", "global")}
        for name, s in sc.SCENARIOS.items()
    }
    return cl.collect(results)


@pytest.mark.slow
def test_every_claim_gets_a_verdict_from_the_fixed_vocabulary(evidence):
    rows = cl.evaluate(evidence)
    assert [r.id for r in rows] == [c.id for c in cl.CLAIMS]
    assert len({r.id for r in rows}) == len(rows)
    for r in rows:
        assert r.verdict in VERDICTS or r.verdict.startswith("depends on "), r
        assert r.value and r.section in ("III", "IV", "V", "VI")
    md = cl.to_markdown(rows)
    assert md.count("\n") == len(rows) + 1  # header, rule, one line per claim
    text = json.dumps([cl.as_json(r) for r in rows])  # plain JSON values
    assert json.loads(text)[0]["id"] == rows[0].id
    assert "shown" in cl.summary(rows)


def _row(e, claim_id):
    return next(c for c in cl.CLAIMS if c.id == claim_id).evaluate(e)


def test_verdicts_follow_the_numbers(evidence):
    e = copy.deepcopy(evidence)
    assert _row(e, "IV.1").verdict == cl.SHOWN
    # global distorted beyond its training error: the claim is contradicted
    e.results["free"]["global"].metrics["shape_distortion"] += 10 * cl.KEPT_SHAPE_MARGIN
    assert _row(e, "IV.1").verdict == cl.CONTRADICTED
    # bio on the wall: no "off the wall" event
    e.results["planar_r"]["bio"].metrics["plane_deviation"] = 0.0
    assert _row(e, "VI.2").verdict == cl.NOT_SHOWN
    # a spill at every angle of global's pour contradicts "global pours into the cup"
    for a in e.extra["pour"]["global"]["spill"].values():
        a["spilled"] = True
    assert _row(e, "VI.4").verdict == cl.CONTRADICTED
    # spilling at one critical angle only: the verdict depends on the fill level
    e.extra["pour"]["bio"]["spill"][60]["spilled"] = True
    e.extra["pour"]["bio"]["spill"][75]["spilled"] = False
    e.extra["pour"]["bio"]["spill"][90]["spilled"] = False
    assert _row(e, "VI.6").verdict.startswith("depends on the fill level")


def test_the_paper_numbers_claim_reads_the_ranges(evidence):
    e = copy.deepcopy(evidence)
    p = e.extra["printed"]
    # the unperturbed value lies inside its own rounding range
    for way in ("short", "long"):
        for key in ("s_g", "angle"):
            v, lo, hi = p[way][key]
            assert lo <= v <= hi
    p["short"]["s_g"] = (cl.PAPER_S_G_Q, cl.PAPER_S_G_Q - 0.1, cl.PAPER_S_G_Q + 0.1)
    p["short"]["angle"] = (cl.PAPER_THETA_Q, 0.0, 1.0)
    assert _row(e, "V.1").verdict == cl.SHOWN


def test_the_glass_stands_under_the_mouth_at_the_goal_pose():
    s = sc.SCENARIOS["pouring"]
    g = ev.pour_geometry(s)
    assert np.linalg.norm(g.mouth_offset) == pytest.approx(ev.BOTTLE_MOUTH)
    # a bottle that sits at the goal pose throughout pours into the glass: never a spill
    t = np.linspace(0.0, 1.0, 11)
    traj = dmpkit.CartesianTrajectory(
        t,
        np.tile(s.goal, (11, 1)),
        *[np.zeros((11, 3))] * 2,
        np.tile(s.q_goal, (11, 1)),
        *[np.zeros((11, 3))] * 2,
        np.zeros(11),
        np.zeros((11, 3)),
    )
    report = ev.pour_report(s, traj)
    assert not any(v["spilled"] for v in report["spill"].values())


def test_frame_independence_is_exact_for_bio_and_global_only():
    s = sc.SCENARIOS["free"]
    x = ev.frame_independence(s, sc.load_demo("free"))
    assert x["global"] <= cl.FRAME_TOL and x["bio"] <= cl.FRAME_TOL
    assert x["original"] > 1e-3


def test_a_shared_coordinate_flattens_original_only():
    s = sc.SCENARIOS["free"]
    x = ev.shared_coordinate_execution(s, sc.load_demo("free"))
    assert x["original"]["z_extent_ratio"] < cl.LOST_EXTENT
    assert x["global"]["z_extent_ratio"] > 0.1 and x["bio"]["z_extent_ratio"] > 0.1


def test_bio_with_its_law_is_the_plain_bio_rollout_and_eq6_as_printed_kicks_harder():
    s, demo = sc.SCENARIOS["free"], sc.load_demo("free")
    x = ev.bio_eq6_as_printed(s, demo)
    plain = (
        dmpkit.OrientationDMP(
            n_kernels=s.n_kernels,
            alpha_z=s.alpha_z,
            beta_z=s.beta_z,
            alpha_x=s.alpha_x,
            formulation="bio",
        )
        .fit(demo.t, demo.quat)
        .rollout(s.q_start, s.q_goal, 1.0 / sc.DEMO_RATE_HZ)
    )
    law = x["law"]["trajectory"]
    np.testing.assert_allclose(law.quat, plain.quat, rtol=0, atol=1e-12)
    # the printed sign offsets the initial acceleration by 2 a b (e_Q,0,d - e_Q,0): far larger
    ratio = x["printed"]["initial_angular_acceleration"] / x["law"]["initial_angular_acceleration"]
    assert ratio > 10.0
    # both end near the goal orientation (the nominal duration ends before the spring has fully
    # settled: within END_ANGLE)
    for label in ("law", "printed"):
        q = x[label]["trajectory"].quat[-1]
        assert 2.0 * np.arccos(min(1.0, abs(q @ s.q_goal))) < END_ANGLE


def test_reach_counts_samples_beyond_the_stretched_arm():
    s = sc.SCENARIOS["pouring"]
    base, _, _ = sc.robot_placement(s)
    t = np.linspace(0.0, 1.0, 5)
    near = np.tile(base + [0.3, 0.0, 0.4], (5, 1))
    far = near.copy()
    far[2] = base + [3.0, 0.0, 0.3]
    zeros = np.zeros((5, 3))
    q = np.tile([1.0, 0.0, 0.0, 0.0], (5, 1))
    make = lambda p: dmpkit.CartesianTrajectory(t, p, zeros, zeros, q, zeros, zeros, t, zeros)  # noqa: E731
    assert ev.reach_report(s, make(near))["outside"] == 0
    assert ev.reach_report(s, make(far))["outside"] == 1
