"""Legendre-Gauss-Radau (LGR) collocation, single-interval and hp, on tau in [-1, 1].

An n-point LGR rule takes tau_0 = -1 and the n - 1 roots of (P_{n-1} + P_n)/(1 + tau). The state
is the degree-n polynomial through the n LGR points and the non-collocated end tau = +1; the
dynamics hold at the n LGR points (GPOPS-style, the transcription the paper's [28] describes).
An hp mesh splits [-1, 1] into K intervals, each with its own n-point rule, sharing the interval
ends so the state is continuous.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def legendre(n: int, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """P_n(tau) and P_{n-1}(tau) by the three-term recurrence (P_{-1} := 0)."""
    tau = np.asarray(tau, dtype=float)
    p_prev, p = np.zeros_like(tau), np.ones_like(tau)
    for k in range(1, n + 1):
        p_prev, p = p, ((2 * k - 1) * tau * p - (k - 1) * p_prev) / k
    return p, p_prev


def _jacobi_matrix_roots(m: int) -> np.ndarray:
    """Roots of the Jacobi polynomial P_m^(0,1) (weight 1 + tau), by Golub-Welsch."""
    if m == 0:
        return np.zeros(0)
    k = np.arange(m, dtype=float)
    # Recurrence coefficients of the monic Jacobi polynomials with alpha = 0, beta = 1.
    diag = 1.0 / ((2 * k + 1) * (2 * k + 3))
    j = np.arange(1, m, dtype=float)
    off = np.sqrt(4 * j * j * (j + 1) ** 2 / ((2 * j + 1) ** 2 * (2 * j) * (2 * j + 2)))
    return np.linalg.eigvalsh(np.diag(diag) + np.diag(off, 1) + np.diag(off, -1))


def _radau_function(n: int, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """q(tau) = P_{n-1} + P_n and its derivative (from the Legendre derivative identity)."""
    p_n, p_nm1 = legendre(n, tau)
    _, p_nm2 = legendre(n - 1, tau)
    # (1 - tau^2) P_k' = k (P_{k-1} - tau P_k) for k = n and k = n - 1.
    d_n = n * (p_nm1 - tau * p_n) / (1 - tau * tau)
    d_nm1 = (n - 1) * (p_nm2 - tau * p_nm1) / (1 - tau * tau)
    return p_n + p_nm1, d_n + d_nm1


def lgr_nodes(n: int) -> np.ndarray:
    """The n LGR points on [-1, 1), ascending, tau_0 = -1."""
    if n < 1:
        raise ValueError(f"an LGR rule needs n >= 1 points, got {n}")
    interior = _jacobi_matrix_roots(n - 1)
    for _ in range(3):  # Newton polish of the eigenvalues on q = P_{n-1} + P_n
        q, dq = _radau_function(n, interior)
        interior = interior - q / dq
    return np.concatenate(([-1.0], np.sort(interior)))


def lgr_weights(tau: np.ndarray) -> np.ndarray:
    """Quadrature weights of the LGR points: 2/n^2 at -1, (1 - tau)/(n P_{n-1}(tau))^2 else.

    Exact for polynomials of degree <= 2n - 2.
    """
    n = len(tau)
    _, p_nm1 = legendre(n, tau)
    w = (1.0 - tau) / (n * p_nm1) ** 2
    w[0] = 2.0 / n**2
    return w


def barycentric_weights(s: np.ndarray) -> np.ndarray:
    """lambda_j = 1 / prod_{k != j} (s_j - s_k), scaled to max |lambda| = 1."""
    diff = s[:, None] - s[None, :]
    np.fill_diagonal(diff, 1.0)
    # Sum of logs instead of a product: no overflow for high degrees.
    log_mag = -np.sum(np.log(np.abs(diff)), axis=1)
    sign = np.prod(np.sign(diff), axis=1)
    return sign * np.exp(log_mag - log_mag.max())


def differentiation_matrix(s: np.ndarray, rows: int | None = None) -> np.ndarray:
    """D[i, j] = l_j'(s_i) for the Lagrange basis on support points s (first ``rows`` rows)."""
    lam = barycentric_weights(s)
    diff = s[:, None] - s[None, :]
    np.fill_diagonal(diff, 1.0)
    D = (lam[None, :] / lam[:, None]) / diff
    np.fill_diagonal(D, 0.0)
    np.fill_diagonal(D, -D.sum(axis=1))
    return D if rows is None else D[:rows]


def interpolation_matrix(s: np.ndarray, q: np.ndarray) -> np.ndarray:
    """E[k, j] = l_j(q_k): values at q of the polynomial through values at s (barycentric)."""
    lam = barycentric_weights(s)
    q = np.asarray(q, dtype=float)
    diff = q[:, None] - s[None, :]
    exact = np.isclose(diff, 0.0, atol=1e-14, rtol=0.0)
    diff[exact] = 1.0
    terms = lam[None, :] / diff
    E = terms / terms.sum(axis=1, keepdims=True)
    hit = exact.any(axis=1)
    E[hit] = exact[hit].astype(float)
    return E


@dataclass(frozen=True)
class LGRRule:
    """One n-point LGR interval on [-1, 1]: support points, differentiation, weights.

    ``support`` holds the n LGR points and +1; ``D`` (n x n+1) maps state values at the support
    points to derivatives at the LGR points; ``w`` (n) integrates over [-1, 1].
    """

    n: int
    support: np.ndarray = field(repr=False)
    D: np.ndarray = field(repr=False)
    w: np.ndarray = field(repr=False)

    @classmethod
    def of(cls, n: int) -> LGRRule:
        tau = lgr_nodes(n)
        support = np.concatenate((tau, [1.0]))
        return cls(n, support, differentiation_matrix(support, rows=n), lgr_weights(tau))


@dataclass(frozen=True)
class HPMesh:
    """K intervals x n LGR points on [-1, 1], sharing interval ends (hp collocation).

    ``tau`` holds the K n + 1 state points, ``D`` ((K n) x (K n + 1)) the block differentiation
    matrix in tau, ``w`` (K n) the quadrature weights of the collocation points (``tau[:-1]``).
    """

    intervals: int
    degree: int
    breaks: np.ndarray = field(repr=False)
    tau: np.ndarray = field(repr=False)
    D: np.ndarray = field(repr=False)
    w: np.ndarray = field(repr=False)

    @classmethod
    def uniform(cls, intervals: int, degree: int) -> HPMesh:
        if intervals < 1:
            raise ValueError(f"an hp mesh needs >= 1 interval, got {intervals}")
        rule = LGRRule.of(degree)
        breaks = np.linspace(-1.0, 1.0, intervals + 1)
        n_col = intervals * degree
        tau = np.empty(n_col + 1)
        D = np.zeros((n_col, n_col + 1))
        w = np.empty(n_col)
        for k in range(intervals):
            half = 0.5 * (breaks[k + 1] - breaks[k])
            cols = slice(k * degree, (k + 1) * degree)
            tau[cols] = breaks[k] + half * (rule.support[:-1] + 1.0)
            D[cols, k * degree : (k + 1) * degree + 1] = rule.D / half
            w[cols] = rule.w * half
        tau[-1] = 1.0
        return cls(intervals, degree, breaks, tau, D, w)

    @property
    def n_collocation(self) -> int:
        return self.intervals * self.degree

    @property
    def n_points(self) -> int:
        return self.n_collocation + 1

    def interpolate(self, values: np.ndarray, q: np.ndarray) -> np.ndarray:
        """State polynomials (values at ``tau``, last axis) evaluated at q in [-1, 1]."""
        values = np.asarray(values, dtype=float)
        q = np.clip(np.asarray(q, dtype=float), -1.0, 1.0)
        k_of = np.clip(np.searchsorted(self.breaks, q, side="right") - 1, 0, self.intervals - 1)
        out = np.empty(values.shape[:-1] + q.shape)
        for k in np.unique(k_of):
            pick = k_of == k
            pts = slice(k * self.degree, (k + 1) * self.degree + 1)
            E = interpolation_matrix(self.tau[pts], q[pick])
            out[..., pick] = values[..., pts] @ E.T
        return out
