"""SLICOT MB03XD (through slycot's extension module) for the eigenvalues of a Hamiltonian."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mgrs_design.linsys import hamiltonian, imaginary_axis_frequencies
from mgrs_design.linsys.hamiltonian_eig import hamiltonian_eigenvalues, structured_solver_available

needs_mb03xd = pytest.mark.skipif(not structured_solver_available(),
                                  reason="this slycot build does not export MB03XD")


def _random_hamiltonian(rng, n):
    A = rng.standard_normal((n, n))
    G = rng.standard_normal((n, n))
    Q = rng.standard_normal((n, n))
    return np.block([[A, G + G.T], [Q + Q.T, -A.T]])


@needs_mb03xd
def test_analytic_first_order_lag_crossing_at_sqrt3():
    """|1/(j w + 1)| = 1/2 at w = sqrt(3) (analytic): the Hamiltonian at gamma = 1/2 has the
    eigenvalues +-j sqrt(3); MB03XD returns them on the axis (real part 0: pairing kept)."""
    H = hamiltonian(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]),
                    np.zeros((1, 1)), 0.5)
    lam, solver = hamiltonian_eigenvalues(H)
    assert solver == "MB03XD"
    assert np.allclose(np.sort(lam.imag), [-math.sqrt(3), math.sqrt(3)], rtol=1e-14)
    assert np.all(lam.real == 0.0)
    assert np.allclose(imaginary_axis_frequencies(H, structured=True), [math.sqrt(3)])


@needs_mb03xd
@pytest.mark.parametrize("n", [1, 2, 5, 20, 60])
def test_eigenvalues_equal_lapack_dgeev_of_the_full_matrix(n):
    """Seeded random Hamiltonians: every eigenvalue of MB03XD has a dgeev eigenvalue within
    1e-9 of the spectrum's scale, and the (lambda, -lambda) pairing is exact."""
    rng = np.random.default_rng(100 + n)
    H = _random_hamiltonian(rng, n)
    lam, _ = hamiltonian_eigenvalues(H)
    ref = np.linalg.eigvals(H)
    scale = np.max(np.abs(ref))
    assert lam.size == 2 * n
    assert max(np.min(np.abs(ref - x)) for x in lam) <= 1e-9 * scale
    assert max(np.min(np.abs(lam - x)) for x in ref) <= 1e-9 * scale
    assert np.array_equal(lam[n:], -lam[:n])


def test_structured_false_is_numpy_eigvals_and_bad_shapes_refused():
    rng = np.random.default_rng(3)
    H = _random_hamiltonian(rng, 4)
    lam, solver = hamiltonian_eigenvalues(H, structured=False)
    assert solver == "dgeev" and np.array_equal(lam, np.linalg.eigvals(H))
    assert hamiltonian_eigenvalues(np.zeros((0, 0)))[0].size == 0
    with pytest.raises(ValueError, match="even order"):
        hamiltonian_eigenvalues(np.zeros((3, 3)))


@needs_mb03xd
def test_axis_frequencies_agree_with_dgeev_on_a_lightly_damped_mode():
    """A resonance 1 / (s^2 + 0.02 s + 1) (peak 1 / 0.02 = 50 near w = 1, analytic) at gamma =
    10: the crossings are where |G(j w)| = 10; both eigensolvers find the same two, and
    |G| there is 10 (direct evaluation)."""
    A = np.array([[0.0, 1.0], [-1.0, -0.02]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    H = hamiltonian(A, B, C, np.zeros((1, 1)), 10.0)
    w1 = imaginary_axis_frequencies(H, structured=True)
    w0 = imaginary_axis_frequencies(H, structured=False)
    assert w1.size == 2 and np.allclose(w1, w0, rtol=1e-10)
    g = np.abs(1.0 / (-(w1 ** 2) + 0.02j * w1 + 1.0))
    assert np.allclose(g, 10.0, rtol=1e-10)


@needs_mb03xd
def test_hamiltonian_blocks_are_the_assembled_hamiltonian_and_give_the_same_crossings():
    """:func:`hamiltonian_blocks` is Boyd, Balakrishnan and Kabamba's eq. (5) as
    :func:`hamiltonian` assembles it (reference, to 1e-13 relative), with D nonzero; the
    block-wise axis test finds the same crossings; below sigma_max(D) both give None."""
    from mgrs_design.linsys import hamiltonian_blocks, imaginary_axis_block_frequencies

    rng = np.random.default_rng(11)
    n, m, p = 12, 3, 4
    A = rng.standard_normal((n, n)) - 4.0 * np.eye(n)
    B, C = rng.standard_normal((n, m)), rng.standard_normal((p, n))
    D = 0.1 * rng.standard_normal((p, m))
    w = np.geomspace(1e-2, 1e2, 400)
    peak = max(np.linalg.svd(C @ np.linalg.solve(1j * x * np.eye(n) - A, B) + D,
                             compute_uv=False)[0] for x in w)
    for gamma in (0.5 * peak, 0.9 * peak, 2.0 * peak):
        H = hamiltonian(A, B, C, D, gamma)
        F, G, Q = hamiltonian_blocks(A, B, C, D, gamma)
        assert np.max(np.abs(np.block([[F, G], [Q, -F.T]]) - H)) <= 1e-13 * np.max(np.abs(H))
        f0 = imaginary_axis_frequencies(H, structured=True)
        f1 = imaginary_axis_block_frequencies(F, G, Q)
        assert f1.size == f0.size and np.allclose(f1, f0, rtol=1e-10)
        assert (f1.size > 0) == (gamma < peak)
    dmax = float(np.linalg.norm(D, 2))
    assert hamiltonian_blocks(A, B, C, D, 0.99 * dmax) is None
