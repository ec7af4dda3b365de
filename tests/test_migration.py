"""The claims of docs/migration.md, measured: movement_primitives' DMPs against dmpkit's
formulations (and pydmps' where it is installed), the guide's code, and every dmpkit call its
tables name (so that the guide cannot rot silently)."""

from __future__ import annotations

import ast
import inspect
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

import dmpkit
from dmpkit._constants import FORMULATIONS, INTEGRATORS, TRAIN_METHODS

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "migration.md"

# -- the bounds the guide states -----------------------------------------------------------
BIO_VS_SMOOTH_SCALING_M = 1e-3  # the guide's claim: smooth_scaling=True is "bio" to under 1 mm
LEAD_PER_DT_SPEED = 1.05  # ... and within dt x peak speed (mp runs one sample ahead); 5 % for
# the speed's peak falling between samples (measured 0.996 at dt = 10 ms)
ONE_SAMPLE_LEAD_M = 1e-5  # the guide's 0.01 mm: mp's sample k vs dmpkit's k + 1 (measured 1e-6)
GAINS_ONLY_M = 2e-3  # the guide's 2 mm with only gains and kernel count matched: dmpkit's own
# LWR training error dominates (measured 0.94 mm, its reproduction error alone is 0.9 mm)
TRANSLATION_M = 1e-3  # the guide's 1 mm: mp's default equals every formulation for a translated
# start and goal, up to the one-sample lead (measured 0.3 mm)
MP_DEFAULT_DIFFERS_M = 0.1  # the guide's "> 10 cm": mp's default vs each formulation for the
# free scenario's new start and goal (measured 0.22 m to 0.33 m)
EMULATED_DEFAULT_M = 1e-3  # the guide's 1 mm: "bio" plus the coupling term vs mp's default; the
# term is held over each step (measured 0.6 mm)
ORIENTATION_REPRO_RAD = 2e-3  # the guide's 2 mrad: the one-sample lead at the demo's angular
# speed (measured 0.6 mrad)
ORIENTATION_DIFFERS_RAD = 0.1  # the guide's "> 0.1 rad": different paths from new orientations
# (measured 0.22 rad)
KERNELS_REL = 1e-12  # centres and widths: the same formulas, round-off only (measured 5e-14)
WEIGHTS_REL = 1e-6  # mp's pseudo-inverse of the normal equations vs dmpkit's banded QR, the
# weights up to the factor alpha_z beta_z (measured 4e-8)
PYDMPS_RATIO = 0.2  # the guide's "more than a factor of 5" (measured 0.08 to 0.13)
PYDMPS_KERNEL_STD_MAX = 5.5  # the guide's "3 to 5 times the standard deviation" (3.15 to 5.14)
PYDMPS_REPRO_FACTOR = 5.0  # the guide's "less than 5 times pydmps' own reproduction error"
# (measured 3x)

# -- the setting of the measurements -------------------------------------------------------
N = 100
DT = 0.002
A, B = 25.0, 6.25  # movement_primitives' alpha_y, beta_y
MP_LIKE = dict(  # the guide's MP_LIKE
    alpha_z=A,
    beta_z=B,
    alpha_x=-np.log(0.01),
    kernel_width=1 / np.sqrt(-np.log(0.8)),
    train="ls",
)
_FREE = dmpkit.scenarios.SCENARIOS["free"]
PAIRS = {  # new starts and goals: the free scenario's (1.6x the demo's length), and a large one
    "free scenario": (_FREE.start, _FREE.goal),
    "large": (np.zeros(3), np.array([-0.8, 0.6, -0.3])),  # 1.04 m, twice the demo's 0.53 m
}


@pytest.fixture(scope="module")
def mp():
    return pytest.importorskip("movement_primitives.dmp")


@pytest.fixture(scope="module")
def demo():
    return dmpkit.scenarios.load_demo("free")  # 7.7 s at 500 Hz, at rest at both ends


@pytest.fixture(scope="module")
def mp_models(mp, demo):
    """movement_primitives' DMP fitted to the demo: smooth_scaling=True and the default."""
    models = {}
    for smooth in (True, False):
        m = mp.DMP(
            n_dims=3,
            execution_time=demo.t[-1],
            dt=DT,
            n_weights_per_dim=N,
            smooth_scaling=smooth,
        )
        m.imitate(demo.t, demo.pos)
        models[smooth] = m
    return models


@pytest.fixture(scope="module")
def bio(demo):
    return dmpkit.DMP(n_kernels=N, formulation="bio", **MP_LIKE).fit(demo.t, demo.pos)


def mp_open_loop(model, start, goal, dt=DT):
    model.dt_ = dt
    model.configure(start_y=np.asarray(start, float), goal_y=np.asarray(goal, float))
    _, y = model.open_loop()
    return y


def largest(a, b):
    assert a.shape == b.shape
    return float(np.linalg.norm(a - b, axis=-1).max())


def angle(q1, q2):
    return 2 * np.arccos(np.clip(np.abs(np.sum(q1 * q2, axis=-1)), 0.0, 1.0))


# -- movement_primitives -------------------------------------------------------------------
@pytest.mark.slow
def test_kernels_and_weights_match(mp_models, bio):
    ft = mp_models[True].forcing_term
    assert np.abs(ft.centers - bio.centers).max() <= KERNELS_REL
    assert np.abs(ft.widths - bio.widths).max() <= KERNELS_REL * bio.widths.max()
    w_mp = mp_models[True].get_weights().reshape(3, N).T  # the guide's conversion
    assert np.abs(w_mp / (A * B) - bio.weights).max() <= WEIGHTS_REL * np.abs(bio.weights).max()


@pytest.mark.parametrize("pair", PAIRS)
def test_smooth_scaling_is_bio(mp_models, bio, pair):
    start, goal = PAIRS[pair]
    y_mp = mp_open_loop(mp_models[True], start, goal)
    traj = bio.rollout(start, goal, dt=DT, integrator="rk4")
    diff = largest(y_mp, traj.pos)
    assert diff < BIO_VS_SMOOTH_SCALING_M
    assert diff <= LEAD_PER_DT_SPEED * DT * np.linalg.norm(traj.vel, axis=1).max()
    assert largest(y_mp[:-1], traj.pos[1:]) < ONE_SAMPLE_LEAD_M  # mp is one sample ahead


def test_lead_grows_with_dt(mp_models, bio):
    """At mp's default dt = 0.01 s the lead is five times as long, and so is the difference."""
    start, goal = PAIRS["large"]
    dt = 0.01
    y_mp = mp_open_loop(mp_models[True], start, goal, dt=dt)
    traj = bio.rollout(start, goal, dt=dt, integrator="rk4")
    diff = largest(y_mp, traj.pos)
    assert diff <= LEAD_PER_DT_SPEED * dt * np.linalg.norm(traj.vel, axis=1).max()
    assert diff > BIO_VS_SMOOTH_SCALING_M  # the 1 mm holds at dt = 2 ms, not at mp's default


def test_ridge_and_time_scaling_match(mp, demo, bio):
    """regularization_coefficient is dmpkit's ridge, and execution_time_ is dmpkit's tau."""
    lam, t2 = 1e-2, 2 * demo.t[-1]
    m = mp.DMP(n_dims=3, execution_time=t2, dt=DT, n_weights_per_dim=N, smooth_scaling=True)
    m.imitate(demo.t, demo.pos, regularization_coefficient=lam)
    ridge = dmpkit.DMP(n_kernels=N, formulation="bio", **dict(MP_LIKE, ridge=lam))
    ridge.fit(demo.t, demo.pos)
    w_mp = m.get_weights().reshape(3, N).T / (A * B)
    assert np.abs(w_mp - ridge.weights).max() <= WEIGHTS_REL * np.abs(ridge.weights).max()
    start, goal = PAIRS["large"]
    traj = ridge.rollout(start, goal, dt=DT, tau=t2, integrator="rk4")
    assert traj.t[-1] == pytest.approx(t2)
    assert largest(mp_open_loop(m, start, goal), traj.pos) < BIO_VS_SMOOTH_SCALING_M


@pytest.mark.parametrize("pair", PAIRS)
def test_smooth_scaling_is_bio_with_only_gains_matched(mp_models, demo, pair):
    start, goal = PAIRS[pair]
    dmp = dmpkit.DMP(n_kernels=N, alpha_z=A, beta_z=B, formulation="bio").fit(demo.t, demo.pos)
    traj = dmp.rollout(start, goal, dt=DT, integrator="rk4")
    assert largest(mp_open_loop(mp_models[True], start, goal), traj.pos) < GAINS_ONLY_M


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_mp_default_is_every_formulation_for_a_translation(mp_models, demo, formulation):
    shift = np.array([0.3, -0.2, 0.1])
    start, goal = demo.pos[0] + shift, demo.pos[-1] + shift
    dmp = dmpkit.DMP(n_kernels=N, formulation=formulation, **MP_LIKE).fit(demo.t, demo.pos)
    traj = dmp.rollout(start, goal, dt=DT, integrator="rk4")
    assert largest(mp_open_loop(mp_models[False], start, goal), traj.pos) < TRANSLATION_M


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_mp_default_has_no_formulation(mp_models, demo, formulation):
    start, goal = PAIRS["free scenario"]
    dmp = dmpkit.DMP(n_kernels=N, formulation=formulation, **MP_LIKE).fit(demo.t, demo.pos)
    traj = dmp.rollout(start, goal, dt=DT, integrator="rk4")
    assert largest(mp_open_loop(mp_models[False], start, goal), traj.pos) > MP_DEFAULT_DIFFERS_M


@pytest.mark.parametrize("pair", PAIRS)
def test_mp_default_is_bio_with_a_coupling_term(mp_models, bio, pair):
    start, goal = PAIRS[pair]
    y_mp = mp_open_loop(mp_models[False], start, goal)
    run = bio.start(start, goal, integrator="rk4")  # the guide's loop
    c = A * B * ((goal - start) - (bio.demo_goal - bio.demo_start))
    path = [run.pos]
    for _ in range(len(y_mp) - 1):
        run.step(DT, coupling=c * run.phase)
        path.append(run.pos)
    assert largest(y_mp, np.array(path)) < EMULATED_DEFAULT_M


@pytest.mark.slow
def test_cartesian_smooth_scaling_against_bio(mp, demo):
    m = mp.CartesianDMP(execution_time=demo.t[-1], dt=DT, n_weights_per_dim=N, smooth_scaling=True)
    m.imitate(demo.t, np.hstack([demo.pos, demo.quat]))  # the (T, 7) pqs layout
    cdmp = dmpkit.CartesianDMP(n_kernels=N, formulation="bio", **MP_LIKE)
    cdmp.fit(demo.t, demo.pos, demo.quat)
    cases = {
        "demo": (demo.pos[0], demo.pos[-1], demo.quat[0], demo.quat[-1]),
        "free scenario": (_FREE.start, _FREE.goal, _FREE.q_start, _FREE.q_goal),
    }
    diffs = {}
    for name, (p0, g, q0, qg) in cases.items():
        m.configure(start_y=np.r_[p0, q0], goal_y=np.r_[g, qg])
        _, pqs = m.open_loop()
        ctraj = cdmp.rollout(p0, g, q0, qg, dt=DT, integrator="rk4")
        assert largest(pqs[:, :3], ctraj.pos) < BIO_VS_SMOOTH_SCALING_M
        diffs[name] = float(angle(pqs[:, 3:], ctraj.quat).max())
    assert diffs["demo"] < ORIENTATION_REPRO_RAD
    assert diffs["free scenario"] > ORIENTATION_DIFFERS_RAD


# -- pydmps --------------------------------------------------------------------------------
def test_pydmps_is_closest_to_original(demo):
    pydmps = pytest.importorskip("pydmps")
    dt = 0.01
    p = pydmps.DMPs_discrete(n_dmps=3, n_bfs=N, dt=dt)
    p.imitate_path(y_des=demo.pos.T.copy())
    t_unit = np.linspace(0.0, 1.0, len(demo.t))
    y_repro, _, _ = p.rollout()
    t_samples = (np.arange(len(y_repro)) + 1) * dt  # pydmps' first sample is after one step
    demo_there = np.stack([np.interp(t_samples, t_unit, demo.pos[:, i]) for i in range(3)], 1)
    repro_error = largest(y_repro, demo_there)
    models = {
        f: dmpkit.DMP(n_kernels=N, alpha_z=A, beta_z=B, alpha_x=1.0, formulation=f).fit(
            t_unit, demo.pos
        )
        for f in FORMULATIONS
    }
    std_ratio = np.sqrt(models["original"].widths / p.h)  # kernel std: pydmps' over dmpkit's
    assert 3.0 < std_ratio.min() and std_ratio.max() < PYDMPS_KERNEL_STD_MAX
    for start, goal in PAIRS.values():
        p.y0, p.goal = np.array(start, float), np.array(goal, float)
        y_p, _, _ = p.rollout()
        d = {f: largest(y_p, m.rollout(start, goal, dt=dt).pos[1:]) for f, m in models.items()}
        assert d["original"] < PYDMPS_RATIO * min(d["bio"], d["global"])
        assert d["original"] < PYDMPS_REPRO_FACTOR * repro_error


# -- the guide itself ----------------------------------------------------------------------
def _python_blocks() -> list[str]:
    text = GUIDE.read_text(encoding="utf-8")
    found = re.findall(r"^( *)```python\n(.*?)^\1```", text, flags=re.M | re.S)
    return [textwrap.dedent(body) for _, body in found]


def test_guide_code_runs(mp):
    blocks = _python_blocks()
    assert len(blocks) >= 3, "docs/migration.md lost its Python examples"
    ns: dict = {}
    exec(compile(blocks[0], "migration.md[python block 0]", "exec"), ns)
    assert largest(ns["Y"], ns["traj"].pos) < BIO_VS_SMOOTH_SCALING_M
    w = ns["dmp"].weights
    assert np.abs(ns["W"] - w).max() <= WEIGHTS_REL * np.abs(w).max()
    for i, block in enumerate(blocks[1:], start=1):
        exec(compile(block, f"migration.md[python block {i}]", "exec"), ns)


def _dmpkit_cells() -> list[str]:
    """The cells of the "dmpkit" and "note" columns of every table of the guide."""
    cells: list[str] = []
    columns: list[int] | None = None
    for line in GUIDE.read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            columns = None
            continue
        row = [c.strip() for c in line.strip().strip("|").split("|")]
        if columns is None:
            columns = [i for i, name in enumerate(row) if name in ("dmpkit", "note")]
        elif not set("".join(row)) <= set("-: "):
            cells.extend(row[i] for i in columns)
    return cells


@pytest.fixture(scope="module")
def guide_namespace():
    """What the guide's dmpkit column names its objects: fitted models, a runner, results."""
    t = np.linspace(0.0, 1.0, 101)
    s = t**3 * (10 - 15 * t + 6 * t**2)
    y = np.stack([0.4 * s, 0.2 * s + 0.05 * np.sin(np.pi * s), 0.3 * s], axis=1)
    q = np.zeros((len(t), 4))
    q[:, 0], q[:, 3] = np.cos(0.3 * s), np.sin(0.3 * s)
    dmp = dmpkit.DMP(n_kernels=10).fit(t, y)
    cdmp = dmpkit.CartesianDMP(n_kernels=10).fit(t, y, q)
    return {
        "dmpkit": dmpkit,
        "np": np,
        "numpy": np,
        "dmp": dmp,
        "cdmp": cdmp,
        "run": dmp.start(y[0], y[-1]),
        "traj": dmp.rollout(y[0], y[-1]),
        "ctraj": cdmp.rollout(y[0], y[-1], q[0], q[-1]),
    }


def _parameters(*functions) -> set[str]:
    return {name for f in functions for name in inspect.signature(f).parameters}


OPTION_VALUES = {"formulation": FORMULATIONS, "train": TRAIN_METHODS, "integrator": INTEGRATORS}


def _check(tree: ast.AST, ns: dict, known: set[str], problems: list[str]) -> int:
    """Resolve every attribute chain and call on a known object; check call keywords and option
    values. Returns how many references were checked."""

    def resolve(node):
        if isinstance(node, ast.Name):
            return ns[node.id] if node.id in ns else None
        if isinstance(node, ast.Attribute):
            base = resolve(node.value)
            if base is None:
                return None
            if not hasattr(base, node.attr):
                problems.append(f"{ast.unparse(node)}: no attribute {node.attr!r}")
                return None
            return getattr(base, node.attr)
        return None

    checked = 0
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Load):
            checked += resolve(node) is not None
        elif isinstance(node, ast.keyword) and node.arg in OPTION_VALUES:
            value = node.value
            if isinstance(value, ast.Constant) and value.value not in OPTION_VALUES[node.arg]:
                problems.append(f"{node.arg}={value.value!r} is not an option")
        if not isinstance(node, ast.Call):
            continue
        func = resolve(node.func)
        if func is None:
            if isinstance(node.func, ast.Name) and node.func.id == "_":  # a bare keyword list
                for kw in node.keywords:
                    checked += 1
                    if kw.arg not in known:
                        problems.append(f"{kw.arg}= is not a parameter of the dmpkit calls")
            continue
        try:
            params = inspect.signature(func).parameters
        except (TypeError, ValueError):
            continue
        if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
            continue
        for kw in node.keywords:
            checked += 1
            if kw.arg not in params:
                problems.append(f"{ast.unparse(node)}: no parameter {kw.arg!r}")
    return checked


def test_guide_table_calls_exist(guide_namespace):
    """Every dmpkit call, attribute and keyword that the tables' dmpkit column names exists
    (no movement_primitives needed)."""
    ns = guide_namespace
    known = _parameters(
        dmpkit.DMP.__init__,
        dmpkit.DMP.fit,
        dmpkit.DMP.rollout,
        dmpkit.DMP.start,
        dmpkit.CartesianDMP.fit,
        dmpkit.CartesianDMP.rollout,
        dmpkit.runners.PointRunner.step,
    )
    problems: list[str] = []
    checked = 0
    cells = _dmpkit_cells()
    assert len(cells) >= 25, "the guide's tables lost their dmpkit column"
    for cell in cells:
        for snippet in re.findall(r"`([^`]+)`", cell):
            if re.fullmatch(r"[A-Za-z_]\w*=", snippet):  # `phase_stop=`
                checked += 1
                if snippet[:-1] not in known:
                    problems.append(f"{snippet} is not a parameter of the dmpkit calls")
                continue
            keywords = f"_({snippet})"  # `train="ls", ridge=lam` as a call's keyword list
            keyword_like = re.match(r"[A-Za-z_]\w*=[^=]", snippet)
            for source in (keywords, snippet) if keyword_like else (snippet, keywords):
                try:
                    tree = ast.parse(source)
                except SyntaxError:
                    continue
                checked += _check(tree, ns, known, problems)
                break
    assert not problems, sorted(set(problems))
    assert checked >= 60, f"only {checked} references checked: is the table parsed?"
