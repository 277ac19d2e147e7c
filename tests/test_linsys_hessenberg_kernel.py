"""The compiled Hessenberg resolvent (``mgrs_design.linsys.hessenberg_kernel``) against
independent references.

References: NumPy's dense LAPACK solve (``numpy.linalg.solve``, ``zgesv``) of the same
``s I - H`` at every point, python-control's ``frequency_response`` (SLICOT TB05AD) on a
well-conditioned system, and the exact response of a first-order system. Seeded randomness.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
import scipy.linalg as sla

from mgrs_design.linsys import FrequencyEvaluator, freqresp_arrays
from mgrs_design.linsys.hessenberg_kernel import hessenberg_resolvent

EPS = np.finfo(float).eps


def _random_hessenberg(rng, n, m, p):
    """A seeded random upper Hessenberg ``H`` (the Hessenberg form of a Gaussian matrix,
    entries below the subdiagonal exactly zero) with ``Bt`` (n, m), ``Ct`` (p, n)."""
    H = np.triu(sla.hessenberg(rng.standard_normal((n, n))), -1) if n else np.zeros((0, 0))
    return H, rng.standard_normal((n, m)), rng.standard_normal((p, n))


def _dense(H, Bt, Ct, s):
    """``Ct (s_k I - H)^-1 Bt`` by NumPy's dense LU solve, point by point."""
    n = H.shape[0]
    return np.array([Ct @ np.linalg.solve(sk * np.eye(n) - H, Bt) for sk in s]).reshape(
        s.size, Ct.shape[0], Bt.shape[1])


def _kernel(H, Bt, Ct, s):
    out = np.zeros((s.size, Ct.shape[0], Bt.shape[1]), dtype=complex)
    hessenberg_resolvent(H, Bt, Ct, s, out)
    return out


def _rel_each(G, ref):
    """Relative error at each point, in the Frobenius norm."""
    num = np.linalg.norm((G - ref).reshape(G.shape[0], -1), axis=1)
    return num / np.linalg.norm(ref.reshape(ref.shape[0], -1), axis=1)


def _rel(G, ref):
    """Largest relative error over the points."""
    return float(np.max(_rel_each(G, ref))) if G.size else 0.0


@pytest.mark.parametrize("n", [0, 1, 2, 7, 40, 93])
@pytest.mark.parametrize("m, p", [(6, 9), (9, 6), (3, 3), (1, 4), (4, 1)])
def test_kernel_matches_numpy_dense_solve_on_random_hessenberg(rng, n, m, p):
    """Both sides (``m <= p``: the transposed, reversed system; else the direct one) agree with
    the dense LU of the same matrix to rounding, at points in the left and right half planes,
    on the imaginary axis and near the unit circle."""
    H, Bt, Ct = _random_hessenberg(rng, n, m, p)
    s = np.concatenate([1j * np.logspace(-3, 2, 12), rng.standard_normal(6)
                        + 1j * rng.standard_normal(6), np.exp(1j * np.linspace(0.01, 3.1, 5))])
    G = _kernel(H, Bt, Ct, s)
    if n == 0:
        assert np.array_equal(G, np.zeros_like(G))
        return
    assert _rel(G, _dense(H, Bt, Ct, s)) <= 1e-10


@pytest.mark.parametrize("n", [1, 5, 30, 90])
def test_kernel_near_a_pole_matches_numpy_dense_solve(rng, n):
    """At ``s = lambda (1 + d)`` the response is ~1/d times its size elsewhere. Both solves are
    backward stable, so they differ by at most about ``eps ||H|| kappa / |s - lambda|``
    relative (first-order perturbation of a simple eigenvalue ``lambda`` of condition number
    ``kappa``, Golub and Van Loan Sec. 7.2.2): within 1e-10 at ``d = 1e-4`` and within that
    bound at every point closer in."""
    H, Bt, Ct = _random_hessenberg(rng, n, 6, 9)
    lam, VL, VR = sla.eig(H, left=True, right=True)
    kappa = 1.0 / np.abs(np.sum(VL.conj() * VR, axis=0))    # unit-norm columns
    keep = np.abs(lam) > 1e-3 * np.linalg.norm(H, 2)
    lam, kappa = lam[keep], kappa[keep]
    for d in (1e-4, 1e-6, 1e-8, 1e-10):
        s = lam * (1.0 + d)
        G, ref = _kernel(H, Bt, Ct, s), _dense(H, Bt, Ct, s)
        err = _rel_each(G, ref)
        assert np.all(err <= EPS * np.linalg.norm(H, 2) * kappa / np.abs(s - lam)), d
        if d == 1e-4:
            assert np.max(err) <= 1e-10


@pytest.mark.parametrize("m, p", [(2, 3), (3, 2)])
def test_kernel_pivots_on_a_tiny_diagonal(m, p):
    """``s I - H`` with 1e-15 in its first and last diagonal entries (where the elimination
    of the system and of its transposed, reversed form start) beside a unit subdiagonal:
    elimination without the row swap grows the entries by 1e15 and loses most digits; with
    partial pivoting the kernel agrees with the dense LU (which pivots the same way) to
    rounding, on both sides."""
    rng = np.random.default_rng(7)
    n = 12
    H = np.triu(rng.standard_normal((n, n)), -1)
    s = np.array([1.5 + 0.0j])
    H[0, 0] = H[-1, -1] = 1.5 - 1e-15       # s - h = 1.1e-15 (exact)
    H[1, 0] = H[-1, -2] = 1.0
    Bt, Ct = rng.standard_normal((n, m)), rng.standard_normal((p, n))
    assert _rel(_kernel(H, Bt, Ct, s), _dense(H, Bt, Ct, s)) <= 1e-10


def test_exact_pole_gives_inf_at_that_point_only(rng):
    """An upper triangular ``H`` (a Hessenberg matrix with a zero subdiagonal) has its diagonal
    as exact eigenvalues: at ``s = H[k, k]`` the pivot is exactly zero, and NumPy's dense solve
    raises ``LinAlgError`` on the same matrix; both paths give ``inf`` there, finite elsewhere."""
    n = 6
    H = np.triu(rng.standard_normal((n, n)))
    Bt, Ct, D = rng.standard_normal((n, 2)), rng.standard_normal((3, n)), np.zeros((3, 2))
    s = np.array([0.3j, H[2, 2], 1.0 + 1.0j])
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(s[1] * np.eye(n) - H, Bt)
    for m, p in ((2, 3), (2, 1), (1, 3)):                      # both sides of the kernel
        args = (H, Bt[:, :m], Ct[:p], D[:p, :m])
        for transform in ("hessenberg", "none"):
            G = freqresp_arrays(*args, s, hess=(H, np.eye(n)), transform=transform)
            assert np.all(np.isinf(G[1])) and np.all(np.isfinite(G[[0, 2]]))
    # the double integrator at s = 0: zero pivot in the first column
    G = freqresp_arrays([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]], [0j, 1j])
    assert np.all(np.isinf(G[0])) and G[1, 0, 0] == pytest.approx(-1.0, rel=1e-15)


def test_freqresp_arrays_matches_python_control_frequency_response(rng):
    """A well-conditioned stable system (distinct real poles in [-10, -1] under a random
    orthogonal change of basis): python-control's ``frequency_response`` (SLICOT TB05AD) is
    the reference."""
    n, m, p = 14, 4, 3
    Qo = np.linalg.qr(rng.standard_normal((n, n)))[0]
    A = Qo @ np.diag(-np.linspace(1.0, 10.0, n)) @ Qo.T
    A += 0.3 * Qo @ np.triu(rng.standard_normal((n, n)), 1) @ Qo.T
    B, C, D = rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m))
    w = np.logspace(-2, 3, 40)
    ref = np.moveaxis(ct.frequency_response(ct.ss(A, B, C, D), w).frdata, -1, 0)
    assert _rel(freqresp_arrays(A, B, C, D, 1j * w), ref) <= 1e-10
    ev = FrequencyEvaluator((A, B, C, D), rtol=0)            # its Hessenberg path
    assert ev.method == "hessenberg"
    assert _rel(ev(w / (2 * np.pi)), ref) <= 1e-10
    for sub in ((A, B, C[:1], D[:1]), (A, B[:, :1], C, D[:, :1])):   # p < m and m < p
        refs = np.moveaxis(ct.frequency_response(ct.ss(*sub), w).frdata, -1, 0)
        assert _rel(freqresp_arrays(*sub, 1j * w), refs) <= 1e-10
        assert _rel(FrequencyEvaluator(sub, rtol=0)(w / (2 * np.pi)), refs) <= 1e-10


def test_first_order_system_response_is_exact_on_both_sides():
    """``G = [1 2]^T / (s + 1)`` and its transpose: ``(1 - j w) / (1 + w^2)`` per entry."""
    w = np.array([0.1, 1.0, 10.0])
    exact = (1 - 1j * w) / (1 + w ** 2)
    G = freqresp_arrays([[-1.0]], [[1.0, 2.0]], [[1.0]], [[0.0, 0.0]], 1j * w)
    np.testing.assert_allclose(G[:, 0], exact[:, None] * [1.0, 2.0], rtol=1e-15)
    G = freqresp_arrays([[-1.0]], [[1.0]], [[1.0], [2.0]], [[0.0], [0.0]], 1j * w)
    np.testing.assert_allclose(G[:, :, 0], exact[:, None] * [1.0, 2.0], rtol=1e-15)


@pytest.mark.parametrize("p, m", [(2, 5), (5, 2)])
def test_sibling_equals_a_separate_evaluator_bit_for_bit_with_unequal_sides(rng, p, m):
    """Siblings share the transposed side's rows when ``m <= p`` and solve alone otherwise;
    either way their values are a separate evaluator's bit for bit (reference: that evaluator)."""
    A = np.kron(np.eye(3), np.array([[0.0, 1.0], [-1e-6, -2e-3]]))   # forces the Hessenberg path
    B = rng.standard_normal((6, m))
    S = (A, B, rng.standard_normal((p, 6)), rng.standard_normal((p, m)))
    T = (A, B, rng.standard_normal((m, 6)), rng.standard_normal((m, m)))   # another p
    f = np.logspace(-6, 1, 300)
    evS = FrequencyEvaluator(S, rtol=0.0)
    evT = evS.sibling(T)
    for grid in (f, f[:1], f):
        assert np.array_equal(evS(grid), FrequencyEvaluator(S, rtol=0.0)(grid))
        assert np.array_equal(evT(grid), FrequencyEvaluator(T, rtol=0.0)(grid))
