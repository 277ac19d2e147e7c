"""API contract of mgrs_design.hinf: unpacking, lft with general D22, loop shifting."""

from __future__ import annotations

import numpy as np
import control as ct
import pytest

from helpers import digest, fresh_process_output
from mgrs_design.hinf import HinfResult, hinfnorm, hinfsyn, is_stable, lft
from mgrs_design.hinf.examples import skogestad_sks_plant


def _freq(sys, w):
    return np.asarray(sys(1j * np.asarray(w), squeeze=False))


def test_result_unpacks_like_python_control():
    res = hinfsyn(skogestad_sks_plant(), 1, 1)
    assert isinstance(res, HinfResult)
    K, CL, gamma, info = res
    assert info is res and gamma == res.gamma
    lo, hi = res.bracket
    assert lo <= hi <= res.gamma_design
    assert res.gamma <= res.gamma_design * (1 + 1e-4)
    assert len(res.log) == res.conditioning["iterations"]
    assert res.log[-1].get("design") is True  # the back-off test comes last
    assert all({"gamma", "feasible", "reason"} <= set(rec) for rec in res.log)
    # the certified gamma is the norm of CL, recomputed independently here
    assert hinfnorm(CL)[0] == pytest.approx(gamma, rel=1e-6)
    assert is_stable(CL.A)


def test_lft_matches_python_control_lft_with_d22(rng):
    n, nk = 4, 3
    P = ct.ss(rng.standard_normal((n, n)), rng.standard_normal((n, 3)),
              rng.standard_normal((4, n)), rng.standard_normal((4, 3)))
    K = ct.ss(rng.standard_normal((nk, nk)), rng.standard_normal((nk, 2)),
              rng.standard_normal((1, nk)), 0.1 * rng.standard_normal((1, 2)))
    ours = lft(P, K, n_measurement=2, n_control=1)
    ref = P.lft(K, nu=1, ny=2)  # python-control's implementation, an independent reference
    w = np.logspace(-2, 2, 7)
    assert np.allclose(_freq(ours, w), _freq(ref, w), rtol=1e-9, atol=1e-12)
    arrays = lft((P.A, P.B, P.C, P.D), (K.A, K.B, K.C, K.D), n_measurement=2, n_control=1)
    assert np.array_equal(arrays[0], ours.A)


def test_loop_shifting_d22_same_optimum():
    """A plant and the same plant with y -> y + D22 u admit the same closed loops (K0 maps to
    K = K0 (I + D22 K0)^-1), so the optimal gamma is the same (Zhou, Doyle and Glover 1996,
    Sec. 17.2)."""
    P = skogestad_sks_plant()
    D = P.D.copy()
    d22 = 0.7
    # y = e + d22 u: add d22 to the (y, u) entry; the plant's other entries are unchanged
    D[2, 1] += d22
    P2 = ct.ss(P.A, P.B, P.C, D)
    r1 = hinfsyn(P, 1, 1)
    r2 = hinfsyn(P2, 1, 1)
    assert r2.gamma == pytest.approx(r1.gamma, rel=1e-4)
    # the returned closed loop is F_l(P2, K2) computed by python-control too
    ref = P2.lft(r2.K, nu=1, ny=1)
    w = np.logspace(-2, 3, 9)
    assert np.allclose(_freq(r2.CL, w), _freq(ref, w), rtol=1e-8, atol=1e-10)


def test_same_inputs_same_result_bytes_in_a_fresh_process():
    """The controller's bytes do not depend on the process (hash seed, caches, import order)."""
    a = hinfsyn(skogestad_sks_plant(), 1, 1)
    code = ("from helpers import digest; from mgrs_design.hinf import hinfsyn; "
            "from mgrs_design.hinf.examples import skogestad_sks_plant; "
            "r = hinfsyn(skogestad_sks_plant(), 1, 1); "
            "print(repr(r.gamma), digest(r.K.A, r.K.B, r.K.C, r.K.D), len(r.log))")
    assert fresh_process_output(code) == f"{a.gamma!r} {digest(a.K.A, a.K.B, a.K.C, a.K.D)} " \
                                         f"{len(a.log)}"
