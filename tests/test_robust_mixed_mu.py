"""Mixed-mu upper bound (D-G scalings) and certified lower bounds on cases with known mu."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize as so
import slycot

from mgrs_design.robust.mixed_mu import (FULL_COMPLEX, REAL, REPEATED_COMPLEX, Structure,
                                         certified_beta, mixed_mu_upper)
from mgrs_design.robust.mu_descent import mixed_mu_descent
from mgrs_design.robust.mu_lower import rp_lower, rs_lower_real


def _cplx(rng, n):
    return rng.standard_normal((n, n)) + 1j * rng.standard_normal((n, n))


@pytest.mark.parametrize("solve", [mixed_mu_descent, mixed_mu_upper])
def test_full_complex_block_gives_the_largest_singular_value(solve):
    """Packard and Doyle, "The complex structured singular value", Automatica 29(1), 1993,
    Sec. 3: one full complex block, mu(M) = sigma_max(M)."""
    M = _cplx(np.random.default_rng(0), 4)
    b = solve(M, Structure((FULL_COMPLEX,), (4,)))
    assert b.upper == pytest.approx(np.linalg.norm(M, 2), rel=1e-6)


def test_repeated_complex_scalar_gives_the_spectral_radius():
    """Packard and Doyle 1993, Sec. 3: Delta = delta I complex, mu(M) = rho(M) (the D bound is
    inf over similarities, tight for one repeated scalar up to the optimizer's accuracy)."""
    M = _cplx(np.random.default_rng(1), 4)
    b = mixed_mu_descent(M, Structure((REPEATED_COMPLEX,), (4,)))
    rho = float(np.max(np.abs(np.linalg.eigvals(M))))
    assert rho * (1 - 1e-9) <= b.upper <= rho * (1 + 2e-3)


def test_repeated_real_scalar_bound_is_tight_where_the_complex_bound_is_loose():
    """Analytic: for Delta = delta I real, mu(M) = the largest |real eigenvalue| of M (Packard
    and Doyle 1993, Sec. 9). Eigenvalues (2j, -2j, 0.5, -0.3): real mu 0.5; the complex bound
    of the same repeated scalar is the spectral radius 2 (four times too large)."""
    rng = np.random.default_rng(2)
    T = rng.standard_normal((4, 4))
    R = np.array([[0.0, 2.0, 0, 0], [-2.0, 0.0, 0, 0], [0, 0, 0.5, 0], [0, 0, 0, -0.3]])
    M = (T @ R @ np.linalg.inv(T)).astype(complex)
    mixed = mixed_mu_descent(M, Structure((REAL,), (4,)))
    complex_ = mixed_mu_descent(M, Structure((REPEATED_COMPLEX,), (4,)))
    assert mixed.upper == pytest.approx(0.5, rel=2e-3)
    assert complex_.upper == pytest.approx(2.0, rel=2e-3)
    low = rs_lower_real(M.real, np.zeros(4, dtype=int), n_params=1)
    assert low.value == pytest.approx(0.5, rel=1e-9)        # exhibited: delta = 1 / 0.5


def _rank_one_real_mu(z: np.ndarray) -> float:
    """Exact real mu of ``M = a b^T`` with real scalars (det(I - Delta M) = 1 - sum delta_i z_i,
    z_i = a_i b_i): ``1 / min max|delta_i|`` subject to ``sum delta_i Re z_i = 1`` and
    ``sum delta_i Im z_i = 0``, a linear program (scipy HiGHS)."""
    k = z.size
    c = np.r_[np.zeros(k), 1.0]
    A_eq = np.array([np.r_[z.real, 0.0], np.r_[z.imag, 0.0]])
    A_ub = np.vstack([np.c_[np.eye(k), -np.ones(k)], np.c_[-np.eye(k), -np.ones(k)]])
    res = so.linprog(c, A_ub=A_ub, b_ub=np.zeros(2 * k), A_eq=A_eq, b_eq=[1.0, 0.0],
                     bounds=[(None, None)] * k + [(0, None)], method="highs")
    assert res.status == 0
    return 1.0 / res.x[-1]


def test_rank_one_real_scalars_bound_equals_the_exact_real_mu():
    """Rank-one mixed mu is exact for the D-G bound (Young, "The rank one mixed mu problem and
    'Kharitonov-type' analysis", Automatica 30(12), 1994); its value from the linear program
    above. For z = (1, j): real mu 1, complex mu |z_1| + |z_2| = 2 (Packard and Doyle 1993,
    rank-one case)."""
    a = np.array([1.0, 1.0])
    b = np.array([1.0, 1j])
    M = np.outer(a, b)
    real = mixed_mu_descent(M, Structure((REAL, REAL), (1, 1)))
    cplx = mixed_mu_descent(M, Structure((REPEATED_COMPLEX, REPEATED_COMPLEX), (1, 1)))
    assert real.upper == pytest.approx(1.0, rel=1e-4)
    assert cplx.upper == pytest.approx(2.0, rel=1e-4)
    rng = np.random.default_rng(3)
    for _ in range(3):
        a = rng.standard_normal(4) + 1j * rng.standard_normal(4)
        b = rng.standard_normal(4) + 1j * rng.standard_normal(4)
        M = np.outer(a, b)
        exact = _rank_one_real_mu(a * b)
        bound = mixed_mu_descent(M, Structure((REAL,) * 4, (1,) * 4)).upper
        assert exact * (1 - 1e-9) <= bound <= exact * (1 + 1e-3)
        assert bound < np.sum(np.abs(a * b)) * (1 - 1e-2)      # complex mu is larger


def test_purely_imaginary_scalar_has_zero_real_mu_and_unit_complex_mu():
    """The classic case where real mu is 0 and complex mu is not: M = j with one real scalar,
    1 - j delta never vanishes for real delta (Packard and Doyle 1993, Sec. 9)."""
    M = np.array([[1j]])
    assert mixed_mu_descent(M, Structure((REAL,), (1,))).upper < 1e-3
    assert mixed_mu_descent(M, Structure((REPEATED_COMPLEX,), (1,))).upper == \
        pytest.approx(1.0, rel=1e-9)


def test_mixed_bound_agrees_with_slicot_ab13md():
    """Independent anchor: SLICOT AB13MD (Fan, Tits and Doyle 1991), through slycot, on random
    matrices with three real scalars and one full 3 x 3 complex block."""
    rng = np.random.default_rng(4)
    st = Structure((REAL, REAL, REAL, FULL_COMPLEX), (1, 1, 1, 3))
    for _ in range(3):
        M = _cplx(rng, 6)
        ref = slycot.ab13md(M, np.array([1, 1, 1, 3]), np.array([1, 1, 1, 2]))[0]
        ours = mixed_mu_descent(M, st)
        assert ours.upper == pytest.approx(ref, rel=2e-4)
        sdp = mixed_mu_upper(M, st, rtol=1e-5)
        assert sdp.upper == pytest.approx(ref, rel=2e-4)


def test_every_bound_is_certified_by_its_scalings():
    """The bound is the generalized eigenvalue of the returned (D, G): the LMI holds at it."""
    rng = np.random.default_rng(5)
    st = Structure((REAL, REAL, FULL_COMPLEX), (2, 1, 2))
    M = _cplx(rng, 5)
    b = mixed_mu_descent(M, st)
    assert certified_beta(M, b.D, b.G) == pytest.approx(b.upper, rel=1e-12)
    X = M.conj().T @ b.D @ M + 1j * (b.G @ M - M.conj().T @ b.G) - (b.upper * 1.001) ** 2 * b.D
    assert np.linalg.eigvalsh(0.5 * (X + X.conj().T))[-1] < 0
    assert np.allclose(b.G[3:, 3:], 0) and np.allclose(b.D[3:, 3:], b.D[3, 3] * np.eye(2))


def test_robust_performance_lower_bound_is_exhibited_and_below_the_upper_bound():
    """The lower bound is a perturbation: sigma_max(F_u(M, diag(x) / beta)) >= beta at the
    returned x, so mu_RP >= beta by definition; it never exceeds the certified upper bound."""
    rng = np.random.default_rng(6)
    for _ in range(3):
        M = 0.6 * _cplx(rng, 5)
        idx = np.array([0, 0, 1])
        low = rp_lower(M, 3, idx, n_params=2)
        d = low.x[idx] / low.value
        F = M[3:, 3:] + (M[3:, :3] * d) @ np.linalg.solve(np.eye(3) - M[:3, :3] * d, M[:3, 3:])
        assert np.linalg.norm(F, 2) >= low.value * (1 - 1e-9)
        up = mixed_mu_descent(M, Structure((REAL, REAL, FULL_COMPLEX), (2, 1, 2))).upper
        assert low.value <= up * (1 + 1e-9)


def test_parameter_influence_names_the_block_that_sets_mu_first():
    """Block-diagonal M: mu is the largest of the blocks' own mu (a real scalar's is |m|, a
    full complex block's its largest singular value), so holding the parameter of the 2.0 block
    fixed leaves 0.5 and holding the other leaves 2.0 (analytic)."""
    from mgrs_design.robust.mu_influence import parameter_influence

    st = Structure((REAL, REAL, FULL_COMPLEX), (1, 2, 1))
    M = np.diag([0.5, 2.0, 2.0, 0.1]).astype(complex)
    out = parameter_influence([M], st, [0, 1, 1], ["small", "large"])
    assert [p.parameter for p in out] == ["large", "small"]
    assert [p.channels for p in out] == [2, 1]
    np.testing.assert_allclose([p.peak_mu_rp_without for p in out], [0.5, 2.0], rtol=1e-3)
