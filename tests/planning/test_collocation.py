"""LGR nodes, weights and differentiation against exact polynomial calculus."""

import casadi as ca
import numpy as np
import pytest
from numpy.polynomial import Chebyshev, Legendre

from agv_core.planning.collocation import HPMesh, LGRRule, lgr_nodes

DEGREES = [1, 2, 3, 5, 8, 13, 20, 30, 40]


def _random_poly(degree: int, seed: int) -> Chebyshev:
    """A polynomial of exactly ``degree`` with O(1) values on [-1, 1] (Chebyshev basis)."""
    return Chebyshev(np.random.default_rng(seed).normal(size=degree + 1) / np.sqrt(degree + 1))


def _integral(p: Chebyshev) -> float:
    antiderivative = p.integ()
    return float(antiderivative(1.0) - antiderivative(-1.0))


@pytest.mark.parametrize("n", DEGREES)
def test_nodes_are_minus_one_and_the_roots_of_p_nm1_plus_p_n(n):
    tau = lgr_nodes(n)
    assert tau[0] == -1.0
    assert np.all(np.diff(tau) > 0) and tau[-1] < 1.0
    q = Legendre.basis(n)(tau) + Legendre.basis(n - 1)(tau)
    np.testing.assert_allclose(q, 0.0, atol=1e-12)


def test_three_point_nodes_in_closed_form():
    # Roots of P_2 + P_3 over (1 + tau): (1 +- sqrt 6)/5.
    np.testing.assert_allclose(lgr_nodes(3), [-1, (1 - 6**0.5) / 5, (1 + 6**0.5) / 5], atol=1e-15)


@pytest.mark.parametrize("n", [2, 4, 9])
def test_nodes_match_casadis_radau_points_mirrored(n):
    # casadi gives the n Radau points on (0, 1], the last being 1: the mirror image of LGR.
    mirrored = 1.0 - 2.0 * np.array(ca.collocation_points(n, "radau"))[::-1]
    np.testing.assert_allclose(lgr_nodes(n), mirrored, atol=1e-12)


@pytest.mark.parametrize("n", DEGREES)
def test_quadrature_is_exact_to_degree_2n_minus_2(n):
    rule = LGRRule.of(n)
    tau = rule.support[:-1]
    for degree in range(2 * n - 1):
        exact = (1 - (-1) ** (degree + 1)) / (degree + 1)
        assert rule.w @ tau**degree == pytest.approx(exact, abs=1e-10)
    p = _random_poly(2 * n - 2, seed=n)
    assert rule.w @ p(tau) == pytest.approx(_integral(p), abs=1e-10)


@pytest.mark.parametrize("n", [2, 5, 10])
def test_quadrature_is_not_exact_beyond_2n_minus_2(n):
    # Degree 2n - 1 is the first the rule misses: it has one fixed node, not n free ones.
    rule = LGRRule.of(n)
    tau = rule.support[:-1]
    p = Legendre.basis(2 * n - 1) + Legendre.basis(2 * n - 2)
    assert abs(rule.w @ p(tau) - float(p.integ()(1.0) - p.integ()(-1.0))) > 1e-3


@pytest.mark.parametrize("n", DEGREES)
def test_differentiation_is_exact_for_degree_n(n):
    rule = LGRRule.of(n)
    p = _random_poly(n, seed=100 + n)
    exact = p.deriv()(rule.support[:-1])
    scale = max(1.0, np.max(np.abs(exact)))
    np.testing.assert_allclose(rule.D @ p(rule.support), exact, atol=1e-10 * scale)


@pytest.mark.parametrize(("intervals", "degree"), [(1, 30), (4, 5), (10, 3)])
def test_hp_mesh_differentiates_interpolates_and_integrates_piecewise_polynomials(
    intervals, degree
):
    mesh = HPMesh.uniform(intervals, degree)
    assert mesh.tau.shape == (intervals * degree + 1,)
    assert mesh.tau[0] == -1.0 and mesh.tau[-1] == 1.0
    p = _random_poly(degree, seed=7)
    exact = p.deriv()(mesh.tau[:-1])
    scale = max(1.0, np.max(np.abs(exact)))
    np.testing.assert_allclose(mesh.D @ p(mesh.tau), exact, atol=1e-10 * scale)
    q = np.linspace(-1, 1, 333)
    np.testing.assert_allclose(mesh.interpolate(p(mesh.tau), q), p(q), atol=1e-10)
    p_int = _random_poly(2 * degree - 2, seed=8)
    assert mesh.w @ p_int(mesh.tau[:-1]) == pytest.approx(_integral(p_int), abs=1e-10)


def test_hp_mesh_integrates_a_kink_better_than_one_interval_of_the_same_size():
    # |tau| is not a polynomial; splitting at the kink makes the rule exact.
    f = np.abs
    one = HPMesh.uniform(1, 10)
    two = HPMesh.uniform(2, 5)
    assert abs(two.w @ f(two.tau[:-1]) - 1.0) < 1e-12
    assert abs(one.w @ f(one.tau[:-1]) - 1.0) > 1e-4
