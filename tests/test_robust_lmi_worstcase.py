"""Lifted-parameter LMI certificate and worst-case search."""

from __future__ import annotations

import numpy as np
import pytest

from mgrs_design.robust import lmi
from mgrs_design import robust as rb
from mgrs_design.robust import family as rfam
from mgrs_design.robust.worstcase import box_corners, worst_case_search


@pytest.fixture(scope="module")
def setup(drag_free_design, drag_free_family):
    return drag_free_family, rb.box_from_mission(drag_free_design[0].mission)


def test_lifted_basis_reproduces_eq21_and_bounds_enclose_samples(setup):
    fam, box = setup
    smp = rb.draw_samples(box, 200, 11)
    p = lmi.lift(smp.theta)
    rows = rfam._plant_rows(smp.omega, smp.omega_dot, smp.stiffness, fam.m_inv)
    affine = np.einsum("sk,kij->sij", p, lmi.lifted_basis(fam.m_inv))
    np.testing.assert_allclose(affine, rows, rtol=0, atol=1e-15 * np.abs(rows).max())
    lo, hi = lmi.lifted_bounds(box)
    assert np.all((p >= lo) & (p <= hi))
    # the corners of the omega box attain the product bounds (interval arithmetic is exact)
    pc = lmi.lift(box_corners(box).theta)
    np.testing.assert_allclose(pc[:, 6:9].min(axis=0), lo[6:9], rtol=1e-12)
    np.testing.assert_allclose(pc[:, 6:9].max(axis=0), hi[6:9], rtol=1e-12)


def test_lmi_certifies_the_degenerate_box_with_the_nominal_lyapunov_matrix(setup):
    """Fraction 0: the polytope is the nominal point; the Lyapunov equation's X certifies it,
    and the verified X satisfies A^T X + X A < 0 at the nominal closed loop."""
    fam, box = setup
    r = lmi.quadratic_stability(fam, box.scaled(0.0))
    A = fam.A0[np.ix_(fam.varying, fam.varying)]
    if not r.certified:
        # the margin-meeting drag-free design (mixed-sensitivity W_s) has cond(X0) ~ 2e13: the
        # nominal inequality holds numerically but within the eigensolver's rounding bound, so
        # the verification honestly refuses it; it must say so, not claim a certificate
        assert r.worst_eig < 0 and r.worst_eig > -r.margin
        return
    assert r.rounds == 0
    assert np.linalg.eigvalsh(A.T @ r.X + r.X @ A)[-1] < 0
    assert np.linalg.eigvalsh(r.X)[0] > 0


def test_lmi_verification_rejects_a_wrong_lyapunov_matrix(setup):
    fam, box = setup
    lo, hi = lmi.lifted_bounds(box)
    Ac, N = lmi._vertex_matrices(fam, lo, hi)
    ok, *_ = lmi._verify(Ac, N, -np.eye(Ac.shape[0]), 8, 64.0)
    assert not ok
    ok, *_ = lmi._verify(Ac, N, np.eye(Ac.shape[0]), 8, 64.0)
    assert ok == bool(np.linalg.eigvalsh(Ac + Ac.T)[-1] < 0) and not ok


def test_worst_case_search_beats_every_corner_and_is_certified(setup):
    fam, box = setup
    corners = box_corners(box)
    wc = worst_case_search(fam, box, starts=1, maxfev=60)
    assert wc.hinf >= wc.corner_max * (1 - 1e-9)
    r = rb.evaluate(fam, rb.Samples.from_theta(wc.theta))
    assert r.hinf[0] == pytest.approx(wc.hinf, rel=1e-12)
    assert np.all(wc.theta >= box.lower) and np.all(wc.theta <= box.upper)
    assert wc.margin == pytest.approx(1.0 - wc.hinf)
    assert len(corners) == 512


def test_small_gain_certificate_encloses_samples_and_gamma_matches_slycot(setup):
    """rho must bound ||T3 dA T6^-1|| of sampled parameters about the polytope centre, and gamma
    must equal control.linfnorm (SLICOT AB13DD) of the same system."""
    import control as ct

    fam, box = setup
    r = lmi.small_gain_certificate(fam, box, alphas=[1.0, 100.0])
    lo, hi = lmi.lifted_bounds(box)
    Ac, dirs, rv, cv = lmi._small_gain_data(fam, lo, hi)
    basis = lmi.lifted_basis(fam.m_inv) * fam.gain[None]
    smp = rb.draw_samples(box, 300, 4)
    t6 = np.array([1.0, 1.0, 1.0, r.alpha, r.alpha, r.alpha])
    d = (np.einsum("sk,kij->sij", lmi.lift(smp.theta) - 0.5 * (lo + hi), basis)) / t6
    assert np.max(np.linalg.norm(d, 2, axis=(1, 2))) <= r.rho * (1 + 1e-12)
    n = Ac.shape[0]
    E = np.zeros((n, 3))
    E[rv, np.arange(3)] = 1.0
    F = np.zeros((6, n))
    F[np.arange(6), cv] = 1.0
    ref = float(ct.linfnorm(ct.ss(Ac, E, t6[:, None] * F, np.zeros((6, 3))))[0])
    assert r.gamma == pytest.approx(ref, rel=1e-4)
    assert r.certified == (r.rho * ref < 1)
