"""Results pinned bit for bit: fits, rollouts, batches and runner steps (open and closed loop) of
every model kind, formulation, integrator and rotation mode, through the public API of the
compiled backend. ``scripts/pin_results.py`` writes their digests into
``tests/data/pinned_results.json``; ``test_pinned.py`` recomputes them, so a refactoring that
changes any result in its last bit fails.

Each case returns named float64 arrays; the digest is the SHA-256 of their bytes in order.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterator

import numpy as np

import dmpkit

T = np.linspace(0.0, 1.2, 301)
_S = T / T[-1]
_MJ = 10 * _S**3 - 15 * _S**4 + 6 * _S**5
_BUMP = np.sin(np.pi * _S)
Y0 = np.array([0.1, -0.2, 0.3])
G = np.array([0.6, 0.4, -0.1])
Y = Y0 + _MJ[:, None] * (G - Y0) + 0.05 * _BUMP[:, None] * np.array([0.0, 1.0, 1.0])


def _qexp_half(r: np.ndarray) -> np.ndarray:
    th = np.linalg.norm(r, axis=-1, keepdims=True)
    safe = np.where(th > 0, th, 1.0)
    return np.concatenate([np.cos(th / 2), np.sin(th / 2) * r / safe], axis=-1)


_R0 = np.array([0.1, 0.2, -0.1])
_R1 = np.array([0.8, -0.4, 0.6])
Q = _qexp_half(_R0 + _MJ[:, None] * (_R1 - _R0) + 0.1 * _BUMP[:, None] * np.array([1.0, 0, -1.0]))
# a 7-D joint-space demonstration and a 2-D stroke
Y7 = np.stack([np.sin((j + 1) * 0.7 * _MJ + 0.1 * j) for j in range(7)], axis=1)
Y2 = np.stack([_MJ, 0.3 * np.sin(2 * np.pi * _MJ) + 0.5 * _MJ], axis=1)

PARAMS = dict(n_kernels=25, alpha_z=48.0, beta_z=12.0)
ROTATIONS = {
    "free": "free",
    "workbench": dmpkit.Workbench((0, 0, 1)),
    "planar": dmpkit.Planar((0.0, 1.0, 0.0), demo_normal=(1.0, 0.0, 0.0)),
}
NEW_START = np.array([0.0, 0.1, 0.2])
NEW_GOAL = np.array([-0.4, 0.6, 0.0])
Q_START = _qexp_half(np.array([0.3, -0.2, 0.1]))
Q_GOAL = _qexp_half(np.array([-0.9, 0.5, 1.4]))

Arrays = dict[str, np.ndarray]


def digest(arrays: Arrays) -> str:
    h = hashlib.sha256()
    for name, a in arrays.items():
        h.update(name.encode())
        h.update(np.ascontiguousarray(np.asarray(a, dtype=np.float64)).tobytes())
    return h.hexdigest()


def _fields(obj, names: str) -> Arrays:
    return {n: np.asarray(getattr(obj, n)) for n in names.split()}


def _steps(run, n: int, dt: float, fields: str, feed: Callable | None = None) -> Arrays:
    """``n`` steps of a runner, its state after each (``feed(k, run)`` gives step keywords)."""
    out: dict[str, list] = {f: [] for f in fields.split()}
    for k in range(n):
        run.step(dt, **(feed(k, run) if feed else {}))
        for f in out:
            out[f].append(np.asarray(getattr(run, f), dtype=float).ravel())
    return {f: np.concatenate(v) for f, v in out.items()}


def _point_cases() -> Iterator[tuple[str, Callable[[], Arrays]]]:
    for form in dmpkit.FORMULATIONS:
        for train in ("lwr", "ls"):
            dmp = dmpkit.PositionDMP(formulation=form, train=train, **PARAMS).fit(T, Y)
            yield f"position/{form}/{train}/weights", lambda d=dmp: _fields(d, "weights")
            for integ in ("euler", "rk4"):
                for rname, rot in ROTATIONS.items():
                    if form != "global" and rname != "free":
                        continue

                    def roll(d=dmp, i=integ, r=rot):
                        tr = d.rollout(
                            NEW_START,
                            NEW_GOAL,
                            0.004,
                            tau=1.3,
                            rotation=r,
                            integrator=i,
                            initial_velocity="demo",
                        )
                        return _fields(tr, "t pos vel acc phase")

                    yield f"position/{form}/{train}/{integ}/{rname}/rollout", roll
        dmp = dmpkit.PositionDMP(formulation=form, **PARAMS).fit(T, Y)
        rng = np.random.default_rng(7)
        starts = NEW_START + rng.normal(0, 0.1, (5, 3))
        goals = NEW_GOAL + rng.normal(0, 0.1, (5, 3))
        weights = dmp.weights + rng.normal(0, 1.0, (5,) + dmp.weights.shape)

        def batch(d=dmp, s=starts, g=goals):
            return _fields(d.rollout_batch(s, g, 0.004, integrator="rk4"), "t pos vel acc phase")

        def wbatch(d=dmp, s=starts, g=goals, w=weights):
            return _fields(d.rollout_batch(s, g, 0.004, weights=w), "t pos vel acc phase")

        def obstacles(d=dmp):
            tr = d.rollout(NEW_START, NEW_GOAL, 0.002, obstacles=[[-0.2, 0.35, 0.1]])
            return _fields(tr, "t pos vel acc phase")

        def runner(d=dmp):
            run = d.start(NEW_START, NEW_GOAL, integrator="rk4")
            a = _steps(run, 150, 0.002, "pos vel acc phase")
            run.set_goal([-0.3, 0.5, 0.1])
            b = _steps(run, 150, 0.002, "pos vel acc phase")
            return {**a, **{k + "2": v for k, v in b.items()}}

        def closed(d=dmp):
            run = d.start(
                NEW_START,
                NEW_GOAL,
                phase_stop=1e3,
                goal_filter=10.0,
                obstacles=dmpkit.Obstacles([[-0.1, 0.3, 0.15]], gamma=500.0),
            )

            def feed(k, r):
                kw = {"actual": r.pos + 0.01 * np.sin(0.1 * k), "coupling": [0.1, -0.2, 0.05]}
                if k % 7 == 3:
                    kw["y"] = r.pos + 1e-3
                    kw["yd"] = r.vel * 0.99
                if k == 60:
                    r.set_goal([-0.2, 0.4, 0.3])
                return kw

            return _steps(run, 300, 0.002, "pos vel acc phase current_goal", feed)

        yield f"position/{form}/batch", batch
        yield f"position/{form}/weight_batch", wbatch
        yield f"position/{form}/obstacles", obstacles
        yield f"position/{form}/runner", runner
        yield f"position/{form}/closed_loop", closed
        for dims, y in ((2, Y2), (7, Y7)):
            nd = dmpkit.DMP(formulation=form, **PARAMS).fit(T, y)
            s0 = np.linspace(-0.3, 0.3, dims)
            g0 = s0 + np.linspace(0.5, -0.4, dims)

            def nd_roll(d=nd, s=s0, g=g0):
                return _fields(d.rollout(s, g, 0.004, integrator="rk4"), "t pos vel acc phase")

            def nd_run(d=nd, s=s0, g=g0):
                run = d.start(s, g, goal_filter=5.0)

                def feed(k, r):
                    if k == 40:
                        r.set_goal(g + 0.1)
                    return {"coupling": np.full(len(s), 0.05)} if k % 3 == 0 else {}

                return _steps(run, 200, 0.003, "pos vel acc phase", feed)

            yield f"dmp{dims}/{form}/weights", lambda d=nd: _fields(d, "weights")
            yield f"dmp{dims}/{form}/rollout", nd_roll
            yield f"dmp{dims}/{form}/runner", nd_run


def _orientation_cases() -> Iterator[tuple[str, Callable[[], Arrays]]]:
    for form in dmpkit.FORMULATIONS:
        odmp = dmpkit.OrientationDMP(formulation=form, **PARAMS).fit(T, Q)
        yield f"orientation/{form}/weights", lambda d=odmp: _fields(d, "weights")
        for integ in ("euler", "rk4"):
            for branch in ("demo", "short", "long"):

                def roll(d=odmp, i=integ, b=branch):
                    tr = d.rollout(
                        Q_START,
                        Q_GOAL,
                        0.004,
                        tau=1.1,
                        integrator=i,
                        branch=b,
                        initial_velocity="demo",
                    )
                    return _fields(tr, "t quat omega omega_dot error phase")

                yield f"orientation/{form}/{integ}/{branch}/rollout", roll
        rng = np.random.default_rng(3)
        qs = np.array([_qexp_half(rng.normal(0, 0.3, 3)) for _ in range(4)])

        def batch(d=odmp, qs=qs):
            tr = d.rollout_batch(qs, Q_GOAL, 0.004, integrator="rk4")
            return _fields(tr, "t quat omega omega_dot error phase")

        def runner(d=odmp):
            run = d.start(Q_START, Q_GOAL, phase_stop=100.0, goal_filter=8.0)

            def feed(k, r):
                kw = {
                    "actual_q": _qexp_half(np.array([0.01 * k, 0.0, 0.0])),
                    "coupling": [0.0, 0.1, 0.0],
                }
                if k % 11 == 5:
                    kw["q"] = r.quat
                    kw["omega"] = r.omega * 1.01
                if k == 50:
                    r.set_goal(_qexp_half(np.array([0.5, 0.4, -0.6])))
                return kw

            return _steps(run, 250, 0.002, "quat omega omega_dot error phase current_goal", feed)

        yield f"orientation/{form}/batch", batch
        yield f"orientation/{form}/runner", runner


CARTESIAN_FIELDS = "t pos vel acc quat omega omega_dot error phase"


def _cartesian_cases() -> Iterator[tuple[str, Callable[[], Arrays]]]:
    for form in dmpkit.FORMULATIONS:
        cdmp = dmpkit.CartesianDMP(formulation=form, **PARAMS).fit(T, Y, Q)

        def roll(d=cdmp):
            tr = d.rollout(
                NEW_START,
                NEW_GOAL,
                Q_START,
                Q_GOAL,
                0.004,
                integrator="rk4",
                rotation=(dmpkit.Workbench((0, 0, 1)), "free"),
            )
            return _fields(tr, CARTESIAN_FIELDS)

        def obst(d=cdmp):
            tr = d.rollout(
                NEW_START, NEW_GOAL, Q_START, Q_GOAL, 0.002, obstacles=[[-0.2, 0.35, 0.1]]
            )
            return _fields(tr, CARTESIAN_FIELDS)

        def batch(d=cdmp):
            rng = np.random.default_rng(11)
            w = d.weights + rng.normal(0, 1.0, (3,) + d.weights.shape)
            tr = d.rollout_batch(
                NEW_START + rng.normal(0, 0.05, (3, 3)), NEW_GOAL, Q_START, Q_GOAL, 0.004, weights=w
            )
            return _fields(tr, CARTESIAN_FIELDS)

        def runner(d=cdmp):
            run = d.start(NEW_START, NEW_GOAL, Q_START, Q_GOAL, phase_stop=50.0, goal_filter=6.0)

            def feed(k, r):
                kw = {"actual": r.pos + 0.005, "actual_q": r.quat, "coupling": np.full(6, 0.02)}
                if k % 9 == 4:
                    kw.update(y=r.pos, yd=r.vel, q=r.quat, omega=r.omega)
                if k == 70:
                    r.set_goal([-0.3, 0.5, 0.2], _qexp_half(np.array([0.5, 0.4, -0.6])))
                return kw

            return _steps(run, 200, 0.002, "pos vel acc quat omega omega_dot phase", feed)

        def open_runner(d=cdmp):
            run = d.start(NEW_START, NEW_GOAL, Q_START, Q_GOAL, integrator="rk4")
            out = np.zeros(20)
            rows = []
            for _ in range(200):
                run.step_into(0.002, out)
                rows.append(out.copy())
            return {"state": np.concatenate(rows)}

        yield (
            f"cartesian/{form}/orientation_weights",
            lambda d=cdmp: _fields(d, "orientation_weights"),
        )
        yield f"cartesian/{form}/rollout", roll
        yield f"cartesian/{form}/obstacles", obst
        yield f"cartesian/{form}/weight_batch", batch
        yield f"cartesian/{form}/runner", runner
        yield f"cartesian/{form}/step_into", open_runner


def _clik_cases() -> Iterator[tuple[str, Callable[[], Arrays]]]:
    def track():
        from dmpkit import clik, robots

        robot = robots.KukaLWR4()
        q0 = np.array([0.1, 0.5, -0.2, -1.2, 0.3, 0.6, 0.0])
        p0, quat0 = robot.fk(q0)
        cdmp = dmpkit.CartesianDMP(**PARAMS).fit(T, Y * 0.3, Q)
        tr = cdmp.rollout(p0, p0 + [0.05, -0.08, 0.04], quat0, Q_GOAL, 0.004)
        res = clik.track(robot, q0, tr, dt=0.004)
        return {"q": res.q, "qdot": res.qdot, "pos": res.pos, "quat": res.quat}

    yield "clik/lwr4/track", track


def _file_cases() -> Iterator[tuple[str, Callable[[], Arrays]]]:
    models = {
        "position": dmpkit.PositionDMP(**PARAMS).fit(T, Y),
        "dmp": dmpkit.DMP(formulation="bio", **PARAMS).fit(T, Y7),
        "orientation": dmpkit.OrientationDMP(formulation="original", **PARAMS).fit(T, Q),
        "cartesian": dmpkit.CartesianDMP(train="ls", **PARAMS).fit(T, Y, Q),
    }
    for kind, model in models.items():

        def text(m=model):
            return {"json": np.frombuffer(m.to_json().encode(), np.uint8).astype(float)}

        yield f"file/{kind}/to_json", text


def cases() -> Iterator[tuple[str, Callable[[], Arrays]]]:
    """Every pinned case, ``(name, compute)``."""
    yield from _file_cases()
    yield from _point_cases()
    yield from _orientation_cases()
    yield from _cartesian_cases()
    yield from _clik_cases()
