"""A1 to A4 do not depend on the coordinates: seeded random similarities and I/O scalings.

Source: Zhou, Doyle and Glover, *Robust and Optimal Control* (1996), Sec. 14.1 / 17.1: A1
(stabilizable, detectable), A2 (D12, D21 full rank), A3 and A4 (no invariant zero of
(A, B2, C1, D12) or (A, B1, C2, D21) on the imaginary axis) are properties of the system, so
a state similarity ``x = S x'`` and nonsingular scalings of u, y, w and z leave every one of
them unchanged (Zhou et al., Sec. 3.2: invariant zeros are invariant under these maps).

Each plant is built in modal coordinates, where the property is exact, then transformed by
``S = U diag(logspace(0, 4)) V'`` (U, V random orthogonal: condition number 1e4) and diagonal
scalings of every input and output drawn from 10**U(-3, 3).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from mgrs_design.errors import AssumptionError
from mgrs_design.hinf.assumptions import check_assumptions
from mgrs_design.hinf.scaling import normalize

SEEDS = range(12)


def _orthogonal(rng, n):
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


def _modal_plant(rng, *, detectable=True, a3_axis=False, a4_axis=False, near=None):
    """A 6-state plant: two unstable modes, a stable complex pair, two stable real modes.

    m1 = 2 (w), m2 = 1 (u), p1 = 2 (z), p2 = 1 (y); D12 = [0; 1], D21 = [0, 1].
    ``detectable=False``: the unstable mode at +0.5 is invisible to y (A1 fails).
    ``a3_axis``: the complex pair sits on the axis at +-2j and no performance output sees it
    (an invariant zero of (A, B2, C1, D12) at 2j: A3 fails); ``a4_axis``: the same pair is
    reached by no exogenous input (A4 fails). ``near``: the pair is at -near*2 +- 2j instead,
    unseen by z (an invariant zero that close to the axis: a near-failure, not a failure).
    """
    sigma = 0.0 if (a3_axis or a4_axis) else (-2.0 * near if near is not None else -0.7)
    A = np.zeros((6, 6))
    A[0, 0], A[1, 1] = 0.5, 1.3
    A[2:4, 2:4] = [[sigma, 2.0], [-2.0, sigma]]
    A[4, 4], A[5, 5] = -0.4, -3.0
    B1 = rng.standard_normal((6, 2))
    B2 = rng.standard_normal((6, 1))
    C1 = rng.standard_normal((2, 6))
    C2 = rng.standard_normal((1, 6))
    if not detectable:
        C2[:, 0] = 0.0
    if a3_axis or near is not None:
        C1[:, 2:4] = 0.0
    if a4_axis:
        B1[2:4, :] = 0.0
    D11 = np.zeros((2, 2))
    D12 = np.array([[0.0], [1.0]])
    D21 = np.array([[0.0, 1.0]])
    D22 = np.zeros((1, 1))
    return A, B1, B2, C1, C2, D11, D12, D21, D22


def _transform(rng, plant):
    """State similarity with condition number 1e4 and I/O scalings of up to 1e+-3."""
    A, B1, B2, C1, C2, D11, D12, D21, D22 = plant
    n = A.shape[0]
    S = _orthogonal(rng, n) @ np.diag(np.logspace(0, 4, n)) @ _orthogonal(rng, n).T
    Si = np.linalg.inv(S)
    sw, su = 10.0 ** rng.uniform(-3, 3, B1.shape[1]), 10.0 ** rng.uniform(-3, 3, B2.shape[1])
    sz, sy = 10.0 ** rng.uniform(-3, 3, C1.shape[0]), 10.0 ** rng.uniform(-3, 3, C2.shape[0])
    return (Si @ A @ S, Si @ B1 * sw, Si @ B2 * su, sz[:, None] * C1 @ S,
            sy[:, None] * C2 @ S, sz[:, None] * D11 * sw, sz[:, None] * D12 * su,
            sy[:, None] * D21 * sw, sy[:, None] * D22 * su)


def _check(plant):
    nz = normalize(*plant)
    return check_assumptions(nz.A, nz.B1, nz.B2, nz.C1, nz.C2, m2=plant[2].shape[1],
                             p2=plant[4].shape[0])


@pytest.mark.parametrize("seed", SEEDS)
def test_zhou_a1_a4_hold_in_any_coordinates(seed):
    rng = np.random.default_rng(seed)
    plant = _modal_plant(rng)
    base = _check(plant)
    moved = _transform(rng, plant)
    got = _check(moved)
    for key in ("a1_stabilizability_margin", "a1_detectability_margin"):
        assert got[key] > 0 and base[key] > 0, key
    # invariant zeros do not move under similarity and I/O scaling (Zhou et al., Sec. 3.2)
    for key in ("a3_axis_margin", "a4_axis_margin"):
        assert got[key] == pytest.approx(base[key], rel=1e-6), key


@pytest.mark.parametrize("seed", SEEDS)
def test_zhou_a1_undetectable_mode_refused_in_any_coordinates(seed):
    rng = np.random.default_rng(100 + seed)
    plant = _modal_plant(rng, detectable=False)
    for p in (plant, _transform(rng, plant)):
        with pytest.raises(AssumptionError, match=r"A1: \(C2, A\) is not detectable.*0\.5") \
                as exc:
            _check(p)
        assert exc.value.assumption == "A1"


@pytest.mark.parametrize("seed", SEEDS)
def test_zhou_a3_zero_on_axis_refused_in_any_coordinates(seed):
    rng = np.random.default_rng(200 + seed)
    plant = _modal_plant(rng, a3_axis=True)
    for p in (plant, _transform(rng, plant)):
        with pytest.raises(AssumptionError, match=r"A3: .*invariant zero.*2 rad/s") as exc:
            _check(p)
        assert exc.value.assumption == "A3"


@pytest.mark.parametrize("seed", SEEDS)
def test_zhou_a4_zero_on_axis_refused_in_any_coordinates(seed):
    rng = np.random.default_rng(300 + seed)
    plant = _modal_plant(rng, a4_axis=True)
    for p in (plant, _transform(rng, plant)):
        with pytest.raises(AssumptionError, match=r"A4: .*invariant zero.*2 rad/s") as exc:
            _check(p)
        assert exc.value.assumption == "A4"


@pytest.mark.parametrize("which", ["D12", "D21"])
@pytest.mark.parametrize("seed", SEEDS[:4])
def test_zhou_a2_rank_deficient_feedthrough_refused_in_any_coordinates(seed, which):
    rng = np.random.default_rng(400 + seed)
    A, B1, B2, C1, C2, D11, D12, D21, D22 = _modal_plant(rng)
    if which == "D12":       # a second control collinear with the first: rank 1 < m2 = 2
        B2 = np.hstack([B2, rng.standard_normal((6, 1))])
        D12 = np.hstack([D12, 3.0 * D12])
        D22 = np.zeros((1, 2))
    else:                    # a second measurement with the first one's noise: rank 1 < p2 = 2
        C2 = np.vstack([C2, rng.standard_normal((1, 6))])
        D21 = np.vstack([D21, -2.0 * D21])
        D22 = np.zeros((2, 1))
    plant = (A, B1, B2, C1, C2, D11, D12, D21, D22)
    for p in (plant, _transform(rng, plant)):
        with pytest.raises(AssumptionError, match=rf"A2: {which} has rank <") as exc:
            _check(p)
        assert exc.value.assumption == "A2"


@pytest.mark.parametrize("near", [1e-4, 1e-6])
def test_zhou_a3_near_failure_is_a_margin_not_a_refusal(near):
    """An invariant zero at relative damping ``near`` from the axis: A3 holds (the zero is off
    the axis), so the check passes and reports the damping as its margin, in any coordinates."""
    rng = np.random.default_rng(7)
    plant = _modal_plant(rng, near=near)
    for p in (plant, _transform(rng, plant)):
        got = _check(p)
        assert got["a3_axis_margin"] == pytest.approx(near, rel=1e-3)


def test_zhou_a3_near_failure_reaches_the_synthesis_diagnostics():
    """The margin is in the synthesis result, and the synthesis certifies the controller."""
    import control as ct

    from mgrs_design.hinf import hinfsyn

    rng = np.random.default_rng(8)
    A, B1, B2, C1, C2, D11, D12, D21, D22 = _modal_plant(rng, near=1e-4)
    P = ct.ss(A, np.hstack([B1, B2]), np.vstack([C1, C2]),
              np.block([[D11, D12], [D21, D22]]))
    res = hinfsyn(P, 1, 1)
    assert res.conditioning["a3_axis_margin"] == pytest.approx(1e-4, rel=1e-3)
    assert np.isfinite(res.gamma) and res.gamma > 0


def _double_integrator(measure_position=True):
    """x'' = w1 + u (a Jordan block at 0, A nilpotent), z = [x, u], y = x + w2 (or x' + w2:
    then the position is a mode at s = 0 no measurement sees, and A1 fails)."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B1 = np.array([[0.0, 0.0], [1.0, 0.0]])
    B2 = np.array([[0.0], [1.0]])
    C1 = np.array([[1.0, 0.0], [0.0, 0.0]])
    C2 = np.array([[1.0, 0.0]]) if measure_position else np.array([[0.0, 1.0]])
    return (A, B1, B2, C1, C2, np.zeros((2, 2)), np.array([[0.0], [1.0]]),
            np.array([[0.0, 1.0]]), np.zeros((1, 1)))


@pytest.mark.parametrize("seed", SEEDS[:4])
def test_zhou_a1_double_integrator_in_any_coordinates(seed):
    """A nilpotent A (no spectral radius to scale by): measured position passes, measured
    velocity alone is refused as an undetectable mode on the axis at 0 rad/s."""
    rng = np.random.default_rng(500 + seed)
    good = _double_integrator()
    for p in (good, _transform(rng, good)):
        _check(p)
    bad = _double_integrator(measure_position=False)
    with pytest.raises(AssumptionError, match=r"A1: \(C2, A\) is not detectable.*0 rad/s"):
        _check(bad)
    # In coordinates of condition 1e4 the Jordan block's eigenvalues split by about
    # sqrt(eps * 1e4): whether rounding leaves the undetectable one inside the axis band
    # depends on the BLAS (the machine of 16 Dec 2026 refused all four seeds, an AVX2 one
    # two). Either the check refuses, or it reports the mode as unresolved with a detectability margin of 0
    # (the documented contract of :func:`_classify`) and the synthesis refuses the plant: the
    # wrong design never passes.
    moved = _transform(rng, bad)
    try:
        got = _check(moved)
    except AssumptionError as exc:
        assert re.search(r"A1: \(C2, A\) is not detectable.*0 rad/s", str(exc)), exc
    else:
        assert got["a1_unresolved"] >= 1 and got["a1_detectability_margin"] == 0.0, got
        import control as ct

        from mgrs_design.errors import CertificationError, ConvergenceError
        from mgrs_design.hinf import hinfsyn

        A, B1, B2, C1, C2, D11, D12, D21, D22 = moved
        P = ct.ss(A, np.hstack([B1, B2]), np.vstack([C1, C2]),
                  np.block([[D11, D12], [D21, D22]]))
        with pytest.raises((AssumptionError, CertificationError, ConvergenceError)):
            hinfsyn(P, 1, 1)
