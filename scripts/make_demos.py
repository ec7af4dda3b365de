"""Generate the demonstrations shipped in ``python/dmpkit/data/`` (deterministic: no randomness).

The paper's recorded demonstrations (Koutras & Doulgeri 2020) are not public. These stand in
for them: smooth, human-like motions between the paper's start and goal poses (taken from
``dmpkit.scenarios``), at rest at both ends, sampled at 500 Hz over the paper's durations. They
are built by :func:`dmpkit.study.generator.base_demo` (the construction is documented there and
shared with the random demonstrations of :func:`dmpkit.study.generator.generate`); this script
writes and checks them.

How each is built
-----------------
Timing. Human point-to-point motions have bell-shaped speed profiles; the minimum-jerk profile
``s(u) = 10u^3 - 15u^4 + 6u^5`` (Flash & Hogan 1985) reproduces them. Every motion below moves
along a designed smooth curve with progress ``s(t/T)`` (of its arc length, for ``free`` and the
pouring approach): zero velocity and acceleration at both ends, one speed peak in the middle.

``free`` (section V, 7.7 s). A curved reach: the straight line from start to goal plus an arch
(``sin(pi s)``, up and to the side) and a small asymmetric S (``sin(2 pi s)``). The orientation
is ``exp(r(t)/2) * Q0``, with ``r(t) = s r_total + sin(pi s) c``: the rotation vector
``r_total`` from ``Q0`` to ``Q_g`` (the short way) plus a bow ``c`` perpendicular to it, so the
wrist does not turn about one fixed axis. Speed and angular speed: one bell each.

``planar_r`` (section VI, 9.55 s). The letter "R" written in one continuous stroke on the table:
up the stem, round the bowl, back to the stem (the bowl meets the stem: the stroke passes within
1.8 mm of its first pass), out along the leg. The path is a uniform cubic B-spline through
designed via points (control points; the end conditions put the curve's ends exactly at the
start and goal). The spline parameter advances with minimum-jerk timing, so the pen starts and
stops at rest and, as in handwriting, slows where the via points crowd (the turns of the
letter) and is fastest on the straight parts. The pen's orientation is fixed (tool z-axis
pointing down at the table). A pen on a real table is never exactly planar: its height drifts
by a smooth sub-millimetre wobble (``sum_k c_k sin(k pi s)``, 0.3 mm, zero at both ends) and the
goal is ``R_GOAL_Z`` = 0.5 mm above the start. That is the one departure from the scenario's
poses (the paper's goal has ``z = 0`` like its start), checked as such below: with exactly equal
start and goal z, ``original`` refuses the demonstration outright (its threshold is 1e-6 of the
start-goal distance, 0.1 um here); the paper's point is that it encodes a real demonstration
and then fails at execution. The whole stroke stays within 0.62 mm of the table.

``pouring`` (section VI, 9.63 s). Carry upright, then tilt. A person keeps the bottle upright
until it is over the glass. The total rotation ``P = Q_g Q0^-1`` is split by the swing-twist
decomposition ``P = S T``: the twist ``T`` (about the world vertical, -105.7 deg) turns the
bottle about the vertical without tilting it, the swing ``S`` (about a horizontal axis,
104.5 deg) tilts it. The bottle is carried along a 3-D B-spline (a slight lift, an arc over,
a vertical descent onto the glass) with minimum-jerk timing over the first 6.9 s while it turns
by ``s T`` (the same progress ``s``): its tilt from the vertical stays the start's (4.1 deg,
the paper's start quaternion). Over the glass and at rest, it tilts by the swing with a
minimum-jerk progress from 6.9 s to the end (to 108.6 deg). Linear speed: one bell (then at
rest); angular speed: two bells, the yaw's (peak 0.50 rad/s) and the tilt's (1.25 rad/s),
meeting at rest at 6.9 s.

Storage. ``<name>.npz`` with ``t`` (float64, ``k/500`` s), ``pos`` (float32, m), ``quat``
(float32, ``w, x, y, z``, unit and sign-continuous), ``rate_hz`` and a ``description``: float32 is
the resolution of a recording (60 nm, 1e-7 rad) and keeps the files small.

Checks (run on every generation): the samples start at the scenario's poses and end at its goal
pose (for ``planar_r``, ``R_GOAL_Z`` above the scenario's goal, the documented offset), the
motion starts and ends at rest, the speeds are bell-shaped (``free``; ``pouring``: the position
one bell, the angular speed one bell before 6.9 s and one after, at rest between: each rises to
one peak and falls, within 0.1 % of it) or one continuous stroke (``planar_r``: never stops
between start and end); ``planar_r`` stays within ``R_OUT_OF_PLANE_MAX`` of the table and
``original`` encodes it; the pouring bottle's tilt during the transport (farther than 10 cm from
the glass, :func:`dmpkit.metrics.transport_tilt`) never exceeds the start's by more than
``TRANSPORT_TILT_TOL``.

Usage (from the repository root, in the venv)::

    python scripts/make_demos.py            # write python/dmpkit/data/*.npz
    python scripts/make_demos.py --check    # regenerate in memory, compare with the files
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

from dmpkit import DMPError, PositionDMP
from dmpkit.metrics import angular_velocity, transport_tilt
from dmpkit.scenarios import DEMO_RATE_HZ, SCENARIOS
from dmpkit.study.generator import (
    POURING_APPROACH_END,
    R_GOAL_Z,
    R_OUT_OF_PLANE_MAX,
    base_demo,
)

DATA = Path(__file__).resolve().parents[1] / "python" / "dmpkit" / "data"

#: Largest growth of the pouring bottle's tilt (rad) over the start's while it is carried: the
#: yaw leaves the tilt unchanged, so this only absorbs float32 rounding (1e-7 rad) with margin.
TRANSPORT_TILT_TOL = np.radians(0.1)

NAMES = ("free", "planar_r", "pouring")
DESCRIPTIONS = {
    "free": "curved reach, minimum-jerk timing, orientation exp of a bowed rotation-vector path",
    "planar_r": 'letter "R" in one stroke on the table (z within 0.62 mm, goal 0.5 mm up), '
    "B-spline via points, minimum-jerk timing",
    "pouring": "upright transport to the glass turning about the vertical (B-spline, 0-6.9 s), "
    "then the tilt to pour (6.9-9.63 s)",
}


def is_bell(v: np.ndarray, tol: float) -> bool:
    """Rises to its maximum and falls after it, never turning back by more than ``tol``."""
    k = int(np.argmax(v))
    rise, fall = v[: k + 1], v[k:]
    return bool(
        np.all(rise >= np.maximum.accumulate(rise) - tol)
        and np.all(fall <= np.minimum.accumulate(fall) + tol)
    )


def bells(name: str, t: np.ndarray, v: np.ndarray, angular: bool) -> list[np.ndarray]:
    """The pieces of a speed profile that must each be one bell: the pouring angular speed is
    the yaw's bell while the bottle is carried, then the tilt's; every other profile is one."""
    if name == "pouring" and angular:
        k = int(np.searchsorted(t, POURING_APPROACH_END))
        return [v[: k + 1], v[k:]]
    return [v]


def check(name: str, t: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> list[str]:
    """What is wrong with a demo (empty when fine); prints a one-line summary.

    Poses are compared with the scenario's to 1e-6, except the "R"'s goal: the demonstration
    ends ``R_GOAL_Z`` above the scenario's ``demo_goal`` (its documented out-of-plane offset).
    """
    sc = SCENARIOS[name]
    bad = []
    if abs(t[-1] - sc.demo_duration) > 1e-12 or not np.allclose(np.diff(t), 1 / DEMO_RATE_HZ):
        bad.append("time grid")
    goal = sc.demo_goal + (np.array([0.0, 0.0, R_GOAL_Z]) if name == "planar_r" else 0.0)
    if not (
        np.allclose(pos[0], sc.demo_start, atol=1e-6) and np.allclose(pos[-1], goal, atol=1e-6)
    ):
        bad.append("position start/goal")
    for q, ref in ((quat[0], sc.demo_q_start), (quat[-1], sc.demo_q_goal)):
        if abs(abs(float(q @ ref)) - 1.0) > 1e-6:
            bad.append("orientation start/goal")
    speed = np.linalg.norm(np.gradient(pos, t, axis=0), axis=1)
    omega = np.linalg.norm(angular_velocity(t, quat), axis=1)
    for label, v in (("speed", speed), ("angular speed", omega)):
        peak = float(v.max())
        if peak == 0.0:
            continue  # a fixed orientation
        if max(v[0], v[-1]) > 1e-3 * peak:
            bad.append(f"{label} not at rest at the ends")
        if name == "planar_r":
            inner = v[(t > 0.1 * t[-1]) & (t < 0.9 * t[-1])]
            if inner.min() < 0.05 * peak:
                bad.append(f"{label}: the stroke stops in the middle")
        elif not all(is_bell(p, 1e-3 * peak) for p in bells(name, t, v, label != "speed")):
            bad.append(f"{label}: not bell-shaped")
    extra = ""
    if name == "planar_r":
        height = float(np.max(np.abs(pos[:, 2])))
        if height > R_OUT_OF_PLANE_MAX:
            bad.append(f"the stroke leaves the table by {height * 1e3:.2f} mm")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # original warns that it amplifies z: expected
            try:
                PositionDMP(formulation="original").fit(t, pos)
            except DMPError as exc:
                bad.append(f"original cannot encode it: {exc}")
        extra = f", out of plane {height * 1e3:.2f} mm"
    if name == "pouring":
        tilt = transport_tilt(pos, quat, sc.demo_goal, np.eye(3)[sc.tool_axis])
        growth = tilt.max_tilt - float(tilt.tilt[0])
        if not growth <= TRANSPORT_TILT_TOL:
            bad.append(f"the bottle tilts by {np.degrees(growth):.2f} deg while carried")
        extra = (
            f", tilt {np.degrees(tilt.tilt[0]):.2f} deg at the start, "
            f"{np.degrees(tilt.max_tilt):.2f} deg max while carried"
        )
    acc = np.linalg.norm(np.gradient(np.gradient(pos, t, axis=0), t, axis=0), axis=1)
    length = float(np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1)))
    print(
        f"{name:9s} {t.shape[0]} samples, {t[-1]:.2f} s, path {length:.3f} m, "
        f"peak speed {speed.max():.3f} m/s, peak acc {acc.max():.2f} m/s^2, "
        f"peak angular speed {omega.max():.3f} rad/s{extra}"
    )
    return bad


def stored(name: str, t: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> dict[str, np.ndarray]:
    """The arrays of ``<name>.npz`` (positions and quaternions rounded to float32)."""
    return {
        "t": t,
        "pos": pos.astype(np.float32),
        "quat": quat.astype(np.float32),
        "rate_hz": np.array(DEMO_RATE_HZ),
        "description": np.array(DESCRIPTIONS[name]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="compare with the shipped files")
    parser.add_argument("--out", type=Path, default=DATA)
    args = parser.parse_args(argv)
    failed = False
    for name in NAMES:
        demo = base_demo(name)
        t, pos, quat = demo.t, demo.pos, demo.quat
        problems = check(name, t, pos, quat)
        arrays = stored(name, t, pos, quat)
        path = args.out / f"{name}.npz"
        if args.check:
            with np.load(path, allow_pickle=False) as z:
                # float32 rounding may differ in the last bit between platforms' libm.
                if any(
                    not np.allclose(z[k], v, rtol=0, atol=1e-6)
                    for k, v in arrays.items()
                    if k != "description"
                ):
                    problems.append(f"{path} differs from the generator's output")
        elif not problems:
            args.out.mkdir(parents=True, exist_ok=True)
            np.savez_compressed(path, **arrays)
            print(f"  wrote {path} ({path.stat().st_size / 1024:.0f} KB)")
        for p in problems:
            print(f"  PROBLEM {name}: {p}")
        failed |= bool(problems)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
