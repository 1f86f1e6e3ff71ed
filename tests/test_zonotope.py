"""manipulability.zonotope: one definition of the zonotope mathematics, numeric and symbolic, against references."""

import itertools

import casadi as ca
import numpy as np
import pytest

from manipulability.errors import ShapeError
from manipulability.zonotope import (
    cofactor_normal,
    corner_images,
    generalized_cross,
    sign_patterns,
    support_coefficient,
    unit_ball_volume,
    zonotope_facet_normals,
    zonotope_halfspaces,
    zonotope_volume,
    zonotope_volume_expr,
)


@pytest.mark.parametrize("k", [2, 3, 4, 5])
def test_generalized_cross_is_orthogonal_with_the_volume_as_length(k):
    rng = np.random.default_rng(k)
    V = rng.normal(size=(6, k - 1, k))
    nu = generalized_cross(V)
    np.testing.assert_allclose(np.einsum("nik,nk->ni", V, nu), 0.0, atol=1e-12)
    gram = V @ np.swapaxes(V, 1, 2)
    np.testing.assert_allclose(np.linalg.norm(nu, axis=1), np.sqrt(np.linalg.det(gram)), rtol=1e-10)
    # orientation: det [v_1; ...; v_{k-1}; nu] = (-1)^(k-1) |nu|^2 by expansion along the last row (k >= 3), and
    # +|nu|^2 for the counter-clockwise perpendicular of k = 2
    det = np.linalg.det(np.concatenate([V, nu[:, None, :]], axis=1))
    expected = ((-1.0) ** (k - 1) if k >= 3 else 1.0) * np.sum(nu**2, axis=1)
    np.testing.assert_allclose(det, expected, rtol=1e-9)


def test_generalized_cross_of_one_row_and_shapes():
    np.testing.assert_allclose(generalized_cross(np.array([[3.0, 4.0]])), [-4.0, 3.0])
    np.testing.assert_allclose(generalized_cross(np.array([[1.0, 0, 0], [0, 1.0, 0]])), [0, 0, 1.0])
    with pytest.raises(ShapeError, match=r"\(k-1, k\) rows"):
        generalized_cross(np.ones((2, 2)))


@pytest.mark.parametrize("k", [2, 3, 4])
def test_the_symbolic_cross_product_is_the_numeric_one(k):
    rng = np.random.default_rng(10 + k)
    V = rng.normal(size=(k - 1, k))
    sym = ca.SX.sym("v", k - 1, k)
    nu = ca.Function("nu", [sym], [ca.vertcat(*cofactor_normal(sym, ca.det))])
    np.testing.assert_allclose(np.array(nu(V)).ravel(), generalized_cross(V), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("k,m", [(2, 3), (3, 3), (3, 5), (4, 6)])
def test_volume_numeric_symbolic_and_by_hull(k, m):
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(100 * k + m)
    gens = rng.normal(size=(k, m))
    r = rng.uniform(0.5, 2.0, size=m)
    numeric = zonotope_volume((gens * r)[None])[0]
    corners = sign_patterns(m) @ (gens * r).T
    np.testing.assert_allclose(numeric, ConvexHull(corners).volume, rtol=1e-9)
    expr = zonotope_volume_expr([ca.DM(gens[:, j]) for j in range(m)], list(r), det=ca.det, fabs=ca.fabs,
                                hstack=ca.horzcat)
    np.testing.assert_allclose(float(expr), numeric, rtol=1e-12)
    assert zonotope_volume(np.ones((2, k, k - 1))).tolist() == [0.0, 0.0]


def test_support_coefficients_give_the_support_of_the_box_image():
    rng = np.random.default_rng(7)
    k, m = 2, 4
    g = rng.normal(size=(k, m))
    rho = rng.uniform(-0.5, 0.5, size=m)
    r = rng.uniform(0.5, 2.0, size=m)
    b = rng.normal(size=k)
    d = rng.normal(size=k)
    h = d @ b + r @ support_coefficient(d @ g, rho)
    Y = corner_images(g[None], b[None], np.eye(m), rho * r, r)[0]  # A = I: generators are the columns of g
    np.testing.assert_allclose(h, np.max(Y @ d), rtol=1e-12)
    x = ca.SX.sym("x")
    f = ca.Function("c", [x], [support_coefficient(x, 0.3, ca.fabs)])
    assert float(f(-2.0)) == pytest.approx(-0.6 + 2.0)


def test_sign_patterns_are_every_corner_in_product_order():
    S = sign_patterns(3)
    assert S.shape == (8, 3)
    assert [tuple(s) for s in S] == list(itertools.product((-1.0, 1.0), repeat=3))


def test_halfspaces_contain_every_corner_and_touch_the_set():
    rng = np.random.default_rng(3)
    gen = rng.normal(size=(2, 3, 4))
    c = rng.normal(size=(2, 3))
    hs = zonotope_halfspaces(c, gen)
    for i in range(2):
        Y = c[i] + sign_patterns(4) @ gen[i].T
        H = hs.at(i)
        slack = H[:, -1][None, :] - Y @ H[:, :-1].T
        assert np.all(slack >= -1e-12)
        np.testing.assert_allclose(np.min(slack, axis=0), 0.0, atol=1e-12)  # every row is a supporting plane
    nu, valid, subsets = zonotope_facet_normals(gen)
    assert nu.shape == (2, 6, 3) and valid.all() and subsets.shape == (6, 2)
    np.testing.assert_allclose(unit_ball_volume(3), 4 * np.pi / 3)
