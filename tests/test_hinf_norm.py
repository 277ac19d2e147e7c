"""hinfnorm / linf_norm against analytic results and an independent dense frequency sweep."""

from __future__ import annotations

import numpy as np
import control as ct
import pytest

from helpers import random_stable_arrays
from mgrs_design.hinf import hinfnorm, is_stable, has_imaginary_eig, linf_norm


def _dense_sweep_peak(sys, w):
    """Independent reference: largest singular value over a dense frequency grid
    (python-control's own frequency response, batched SVD)."""
    w = np.asarray(w, dtype=float)
    pts = np.exp(1j * w * sys.dt) if sys.dt else 1j * w
    G = np.asarray(sys(pts, squeeze=False)).transpose(2, 0, 1)
    vals = np.linalg.svd(G, compute_uv=False)[:, 0]
    k = int(np.argmax(vals))
    return vals[k], w[k]


def _rss(rng, n, p, m, dt=None):
    """Seeded random stable system (:func:`helpers.random_stable_arrays`)."""
    sys = ct.ss(*random_stable_arrays(rng, n, p, m))
    return ct.c2d(sys, dt) if dt else sys


def test_analytic_first_order_peak_at_dc():
    # |k / (s + a)| peaks at w = 0 with value k / a (analytic)
    g, w = hinfnorm(ct.ss(ct.tf([3.0], [1.0, 0.5])))
    assert g == pytest.approx(6.0, rel=1e-9)
    assert w == 0.0


def test_analytic_second_order_resonance():
    # w0^2 / (s^2 + 2 z w0 s + w0^2): peak 1 / (2 z sqrt(1 - z^2)) at w0 sqrt(1 - 2 z^2)
    z, w0 = 0.05, 7.0
    g, wp = hinfnorm(ct.ss(ct.tf([w0 ** 2], [1.0, 2 * z * w0, w0 ** 2])), rtol=1e-10)
    assert g == pytest.approx(1.0 / (2 * z * np.sqrt(1 - z * z)), rel=1e-8)
    assert wp == pytest.approx(w0 * np.sqrt(1 - 2 * z * z), rel=1e-4)


def test_feedthrough_peak_at_infinity():
    # (s + 1) / (s + 10): |G(0)| = 0.1 rising to |G(inf)| = 1 (analytic)
    g, w = hinfnorm(ct.ss(ct.tf([1.0, 1.0], [1.0, 10.0])))
    assert g == pytest.approx(1.0, rel=1e-9)
    assert w == np.inf


def test_random_mimo_against_dense_sweep(rng):
    w = np.logspace(-3, 3, 4001)
    for _ in range(8):
        sys = _rss(rng, int(rng.integers(2, 9)), 2, 3)
        g, wp = hinfnorm(sys)
        ref, _ = _dense_sweep_peak(sys, w)
        # the sweep can only under-estimate the supremum
        assert ref <= g * (1 + 1e-6)
        # and refining around our peak reproduces it
        fine = np.linspace(0.999 * wp, 1.001 * wp, 201) if np.isfinite(wp) and wp > 0 else [wp]
        if np.isfinite(wp):
            ref2, _ = _dense_sweep_peak(sys, np.asarray(fine, dtype=float))
            assert ref2 == pytest.approx(g, rel=1e-6)


def test_discrete_against_dense_unit_circle_sweep(rng):
    dt = 0.1
    for _ in range(3):
        sysd = _rss(rng, 4, 2, 2, dt)
        g, wp = hinfnorm(sysd)
        assert 0.0 <= wp <= np.pi / dt
        ref, _ = _dense_sweep_peak(sysd, np.linspace(0, np.pi / dt, 8001))
        assert ref <= g * (1 + 1e-6)
        # a grid spacing of pi / (8000 dt) misses at most a few 1e-3 of a sharp peak ...
        assert ref == pytest.approx(g, rel=2e-3)
        # ... and refining around the reported frequency reproduces the norm
        fine = np.clip(np.linspace(0.999 * wp, 1.001 * wp, 201) if wp > 0 else [0.0],
                       0.0, np.pi / dt)
        ref2, _ = _dense_sweep_peak(sysd, fine)
        assert ref2 == pytest.approx(g, rel=1e-6)


def test_state_similarity_invariance(rng):
    sys = _rss(rng, 6, 2, 2)
    T = rng.standard_normal((6, 6)) + 3 * np.eye(6)
    S = np.diag(10.0 ** rng.uniform(-6, 6, 6))
    Ti = np.linalg.inv(T @ S)
    A2, B2, C2 = Ti @ sys.A @ T @ S, Ti @ sys.B, sys.C @ T @ S
    g1, _ = linf_norm(sys.A, sys.B, sys.C, sys.D)
    g2, _ = linf_norm(A2, B2, C2, sys.D)
    assert g2 == pytest.approx(g1, rel=1e-6)


def test_pole_on_imaginary_axis_gives_inf():
    g, w = hinfnorm(ct.ss(ct.tf([1.0], [1.0, 0.0, 4.0])))  # poles at +-2j
    assert g == np.inf
    assert w == pytest.approx(2.0)


def test_unstable_system_linf_norm_documented():
    # L-infinity norm of 1 / (s - 1) is 1 (at w = 0); stability is the caller's check
    sys = ct.ss(ct.tf([1.0], [1.0, -1.0]))
    g, _ = hinfnorm(sys)
    assert g == pytest.approx(1.0, rel=1e-9)
    assert not is_stable(sys.A)
    assert is_stable(np.array([[-1.0]]))
    assert not is_stable(np.array([[1.5]]), dt=0.1)
    assert is_stable(np.array([[0.5]]), dt=0.1)


def test_hamiltonian_test_brackets_the_norm():
    sys = ct.ss(ct.tf([1.0], [1.0, 0.2, 1.0]))  # peak 1 / (2 z sqrt(1 - z^2)), z = 0.1
    peak = 1.0 / (0.2 * np.sqrt(1 - 0.01))
    assert has_imaginary_eig(sys.A, sys.B, sys.C, sys.D, 0.99 * peak)
    assert not has_imaginary_eig(sys.A, sys.B, sys.C, sys.D, 1.01 * peak)
