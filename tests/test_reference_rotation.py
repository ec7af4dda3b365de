"""The scaling rotation R_g (math.md §5) and the demo plane normal of the NumPy reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dmpkit._errors import DMPError
from dmpkit.reference import demo_plane_normal, rodrigues, scaling_rotation

# R_g is built from a handful of products of unit vectors: a few ulps.
ROT_TOL = 1e-12

FREE = ("free", None, None, None)
RNG = np.random.default_rng(7)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _assert_proper(r, n_d, n):
    assert r.shape == (3, 3)
    assert np.allclose(r.T @ r, np.eye(3), rtol=0, atol=ROT_TOL)
    assert abs(np.linalg.det(r) - 1.0) <= ROT_TOL
    assert np.allclose(r @ n_d, n, rtol=0, atol=ROT_TOL)


def _pairs():
    out = []
    for _ in range(10):
        out.append((_unit(RNG.normal(size=3)), _unit(RNG.normal(size=3))))
    n_d = _unit([1.0, 2.0, 3.0])
    out.append((n_d, -n_d))  # opposite
    out.append((n_d, _unit(-n_d + [1e-3, 0.0, 0.0])))  # nearly opposite
    out.append((n_d, _unit(n_d + [1e-7, 0.0, 0.0])))  # nearly equal
    return out


@pytest.mark.parametrize("pair", _pairs())
@pytest.mark.parametrize(
    "rotation",
    [FREE, ("workbench", np.array([0.0, 0.0, 1.0]), None, None),
     ("workbench", np.array([0.3, -2.0, 0.4]), None, None)],
)  # fmt: skip
def test_free_and_workbench_are_proper_and_map_n_d_to_n(pair, rotation):
    n_d, n = pair
    _assert_proper(scaling_rotation(n_d, n, rotation), n_d, n)


def test_free_is_the_minimal_rotation():
    n_d = _unit([1.0, 0.2, -0.3])
    n = _unit([-0.2, 1.0, 0.5])
    r = scaling_rotation(n_d, n, FREE)
    axis = _unit(np.cross(n_d, n))
    assert np.allclose(r @ axis, axis, atol=ROT_TOL)  # rotation about n_d × n
    angle = math.acos(np.clip((np.trace(r) - 1) / 2, -1, 1))
    assert math.isclose(angle, math.acos(n_d @ n), abs_tol=1e-9)


def test_free_degenerate_cases():
    n_d = np.array([0.0, 0.0, 1.0])
    assert np.array_equal(scaling_rotation(n_d, n_d, FREE), np.eye(3))
    # Anti-parallel: half turn about n_d × e_j, j = argmin |n_d,j| = 0 (first on ties) -> e_y.
    r = scaling_rotation(n_d, -n_d, FREE)
    assert np.allclose(r, np.diag([-1.0, 1.0, -1.0]), atol=ROT_TOL)
    n_d = _unit([0.5, 0.1, 0.8])  # j = 1
    r = scaling_rotation(n_d, -n_d, FREE)
    k = _unit(np.cross(n_d, [0.0, 1.0, 0.0]))
    assert np.allclose(r, rodrigues(k, math.pi), atol=ROT_TOL)
    _assert_proper(r, n_d, -n_d)


def test_workbench_identity_and_axis():
    n_d = _unit([1.0, 0.0, 0.2])
    p_w = np.array([0.0, 0.0, 1.0])
    assert np.array_equal(scaling_rotation(n_d, n_d, ("workbench", p_w, None, None)), np.eye(3))
    n = _unit([0.0, 1.0, -0.1])
    r = scaling_rotation(n_d, n, ("workbench", p_w, None, None))
    p_hat = _unit(n - n_d)
    k = _unit(p_w - p_hat * (p_hat @ p_w))
    assert np.allclose(r @ k, k, atol=ROT_TOL)  # the axis is the projection of p̂_W
    # Both directions horizontal: the axis is p̂_W itself, so the workbench plane is preserved.
    n_d, n = _unit([1.0, 0.3, 0.0]), _unit([-0.4, 1.0, 0.0])
    r = scaling_rotation(n_d, n, ("workbench", p_w, None, None))
    assert np.allclose(r @ p_w, p_w, atol=ROT_TOL)
    _assert_proper(r, n_d, n)


def test_workbench_paper_angle_sign():
    """eq. 23 with the right-hand sign: rotating e_x to e_y about +e_z is +90°, e_y to e_x −90°."""
    p_w = np.array([0.0, 0.0, 1.0])
    ex, ey = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    r1 = scaling_rotation(ex, ey, ("workbench", p_w, None, None))
    assert np.allclose(r1, rodrigues(p_w, math.pi / 2), atol=ROT_TOL)
    r2 = scaling_rotation(ey, ex, ("workbench", p_w, None, None))
    assert np.allclose(r2, rodrigues(p_w, -math.pi / 2), atol=ROT_TOL)


def test_workbench_falls_back_to_free():
    n_d = _unit([1.0, 0.0, 0.0])
    n = _unit([0.0, 0.0, 1.0])
    p_w = n - n_d  # along the bisecting-plane normal: its projection vanishes
    r = scaling_rotation(n_d, n, ("workbench", p_w, None, None))
    assert np.array_equal(r, scaling_rotation(n_d, n, FREE))


def test_workbench_anti_parallel_needs_no_special_case():
    n_d = _unit([1.0, 0.5, 0.0])
    r = scaling_rotation(n_d, -n_d, ("workbench", np.array([0.0, 0.0, 1.0]), None, None))
    _assert_proper(r, n_d, -n_d)
    assert np.allclose(r @ [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], atol=ROT_TOL)


def test_planar():
    n_d = _unit([1.0, 0.2, 0.1])
    n = _unit([0.1, -1.0, 0.4])
    p_d = np.array([0.0, 0.0, 2.0])
    p_e = np.array([0.3, 0.1, 1.0])
    r = scaling_rotation(n_d, n, ("planar", p_e, p_d, None))
    _assert_proper(r, n_d, n)
    pd_proj = _unit(p_d - n_d * (n_d @ p_d))
    pe_proj = _unit(p_e - n * (n @ p_e))
    assert np.allclose(r @ pd_proj, pe_proj, atol=ROT_TOL)
    # The demo normal may come from the engine instead of the tuple.
    r2 = scaling_rotation(n_d, n, ("planar", p_e, None, None), p_d)
    assert np.array_equal(r, r2)
    # Flipping one normal turns the pattern over.
    r3 = scaling_rotation(n_d, n, ("planar", -p_e, p_d, None))
    assert np.allclose(r3 @ pd_proj, -pe_proj, atol=ROT_TOL)


def test_planar_refusals():
    n_d = _unit([1.0, 0.0, 0.0])
    n = _unit([0.0, 1.0, 0.0])
    with pytest.raises(DMPError, match="demo_normal"):
        scaling_rotation(n_d, n, ("planar", np.array([0.0, 0.0, 1.0]), None, None), None)
    with pytest.raises(DMPError, match="parallel"):
        scaling_rotation(n_d, n, ("planar", n * 3.0, np.array([0.0, 0.0, 1.0]), None))
    with pytest.raises(DMPError, match="parallel"):
        scaling_rotation(n_d, n, ("planar", np.array([0.0, 0.0, 1.0]), n_d, None))


def test_custom():
    n_d = _unit([1.0, 0.0, 0.0])
    n = _unit([0.0, 1.0, 0.0])
    r = rodrigues(np.array([0.0, 0.0, 1.0]), math.pi / 2)
    assert np.array_equal(scaling_rotation(n_d, n, ("custom", None, None, r)), r)
    with pytest.raises(DMPError, match="orthonormal"):
        scaling_rotation(n_d, n, ("custom", None, None, 1.001 * r))
    with pytest.raises(DMPError, match="proper"):
        scaling_rotation(n_d, n, ("custom", None, None, r @ np.diag([1.0, 1.0, -1.0])))
    with pytest.raises(DMPError, match="n_d"):
        scaling_rotation(n_d, n, ("custom", None, None, np.eye(3)))


def test_unknown_kind():
    with pytest.raises(DMPError, match="kind"):
        scaling_rotation([1.0, 0, 0], [0, 1.0, 0], ("spin", None, None, None))


def test_demo_plane_normal():
    s = np.linspace(0.0, 1.5 * math.pi, 50)
    ccw = np.column_stack([np.cos(s), np.sin(s), np.full_like(s, 0.3)])
    assert np.allclose(demo_plane_normal(ccw), [0.0, 0.0, 1.0], atol=1e-12)
    cw = ccw * [1.0, -1.0, 1.0]
    assert np.allclose(demo_plane_normal(cw), [0.0, 0.0, -1.0], atol=1e-12)
    line = np.outer(np.linspace(0.0, 1.0, 30), [1.0, 2.0, -0.5]) + [0.1, 0.2, 0.3]
    assert demo_plane_normal(line) is None
    assert demo_plane_normal(np.ones((5, 3))) is None
