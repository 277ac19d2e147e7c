"""Warm-started gamma search (``hinfsyn(..., bracket=(lo, hi))``) against the cold search.

Reference: the engine's own cold search on the same plant (expansion from its data-scaled
start, then bisection). Both close the bracket to ``hi <= lo (1 + rtol)`` around the same optimum
and certify the controller at ``hi (1 + backoff)`` by an independent norm computation
(:func:`mgrs_design.hinf.norm.linf_norm`), so the two certified gammas agree within the engine's
certified tolerance: ``rtol`` for each bracket plus ``rtol`` for certification.
"""

from __future__ import annotations

import pytest

from mgrs_design.errors import ConvergenceError, InputError
from mgrs_design.hinf import hinfnorm, hinfsyn
from mgrs_design.hinf.examples import skogestad_sks_plant

RTOL = 1e-4


@pytest.fixture(scope="module")
def cold():
    return hinfsyn(skogestad_sks_plant(), 1, 1, rtol=RTOL)


def _within_certified_tolerance(a, b):
    assert a == pytest.approx(b, rel=3 * RTOL)


def test_warm_bracket_around_the_optimum_gives_the_cold_gamma_in_fewer_tests(cold):
    g = cold.gamma
    warm = hinfsyn(skogestad_sks_plant(), 1, 1, rtol=RTOL, bracket=(g / 1.05, g * 1.05))
    _within_certified_tolerance(warm.gamma, cold.gamma)
    assert warm.conditioning["bracket_widened"] == 0
    assert len(warm.log) < len(cold.log)
    (lo_w, hi_w), (lo_c, hi_c) = warm.bracket, cold.bracket
    assert max(lo_w, lo_c) <= min(hi_w, hi_c)      # both hold the same optimum
    assert hinfnorm(warm.CL)[0] == pytest.approx(warm.gamma, rel=1e-6)   # independent norm


@pytest.mark.parametrize("factors", [(3.0, 4.0), (0.2, 0.3), (1e-3, 2e-3), (50.0, 1e3)],
                         ids=["above", "below", "far-below", "far-above"])
def test_wrong_bracket_is_detected_and_widened(cold, factors):
    """A bracket that does not hold the optimum: the wrong end is moved (counted) and the
    result is the cold one; the number of tests stays bounded."""
    g = cold.gamma
    warm = hinfsyn(skogestad_sks_plant(), 1, 1, rtol=RTOL,
                   bracket=(g * factors[0], g * factors[1]))
    assert warm.conditioning["bracket_widened"] >= 1
    _within_certified_tolerance(warm.gamma, cold.gamma)
    assert len(warm.log) <= 100


def test_widening_is_bounded_by_max_iter(cold):
    """A bracket far below the optimum with a tiny budget: ConvergenceError, not a loop."""
    g = cold.gamma
    with pytest.raises(ConvergenceError, match="max_iter"):
        hinfsyn(skogestad_sks_plant(), 1, 1, rtol=RTOL, bracket=(g * 1e-6, g * 2e-6),
                max_iter=3)


@pytest.mark.parametrize("bad", [(1.0, 1.0), (2.0, 1.0), (0.0, 1.0), (1.0, float("inf")),
                                 ("a", 1.0), (1.0,)])
def test_malformed_bracket_is_refused(bad):
    with pytest.raises(InputError, match="bracket"):
        hinfsyn(skogestad_sks_plant(), 1, 1, bracket=bad)


def test_bracket_and_gamma_max_exclude_each_other():
    with pytest.raises(InputError, match="bracket"):
        hinfsyn(skogestad_sks_plant(), 1, 1, bracket=(1.0, 2.0), gamma_max=3.0)
