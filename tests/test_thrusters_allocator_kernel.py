"""The compiled dual simplex (numba) against the NumPy reference allocator, call by call.

Reference: :class:`mgrs_design.thrusters.Allocator` with ``compiled=False`` (the NumPy
implementation of the same LP, itself checked against scipy's HiGHS and cvxpy in
``test_thrusters_allocator.py``). Both are driven with the same seeded wrench sequences,
including commands outside the achievable set (the HiGHS fallback) and commands beyond the
thrust bounds of single thrusters (saturated vertices), and must give the same solution: the
same method, the same feasibility flag, the same pivot count (one degenerate pivot apart at
most without smoothing, where the LP has alternative optimal bases), thrusts equal to rounding
(the dual simplex's own primal tolerance ``rtol`` relative to ``t_max``).
"""

from __future__ import annotations

import numpy as np
import pytest

from mgrs_design.thrusters import Allocator, load_thruster_config


@pytest.fixture(scope="module")
def cfg():
    return load_thruster_config("weights/thrusters.toml", "weights/mission.toml")


def _walk(cfg, count, rng, step=0.01):
    lo, hi = cfg.envelope_lower, cfg.envelope_upper
    x, out = 0.5 * (lo + hi), np.empty((count, 6))
    for k in range(count):
        x = np.clip(x + rng.normal(scale=step * (hi - lo)), lo, hi)
        out[k] = x
    return out


def _sequences(cfg, seed):
    rng = np.random.default_rng(seed)
    lo, hi = cfg.envelope_lower, cfg.envelope_upper
    rand = rng.uniform(lo, hi, size=(800, 6))
    walk = _walk(cfg, 800, rng)
    mixed = rng.uniform(lo, hi, size=(400, 6))
    mixed[::7] *= 3.0            # outside the achievable set: fallback, flagged infeasible
    mixed[3::11] *= 1.3          # near and beyond the box: saturated thrusters
    return {"random": rand, "walk": walk, "mixed": mixed}


def _compare(cfg, wrenches, **kw):
    a = Allocator(cfg, **kw)
    r = Allocator(cfg, compiled=False, **kw)
    assert a.compiled and not r.compiled
    worst, methods, infeasible, saturated = 0.0, set(), 0, 0
    for F in wrenches:
        x, y = a.allocate(F), r.allocate(F)
        assert (x.method, x.feasible) == (y.method, y.feasible)
        if kw.get("smoothing", 0.0) > 0:
            assert x.iterations == y.iterations
        else:
            # without smoothing the fuel LP is degenerate (optimal bases with the same thrusts):
            # whether the warm basis already passes the optimality test, or needs one
            # degenerate pivot, depends on a reduced cost at rounding level, i.e. on the BLAS
            # (identical counts on the machine of 16 Dec 2026, 48 of 2000 calls one pivot
            # apart on an AVX2 one); the thrusts below must agree either way
            assert abs(x.iterations - y.iterations) <= 1
        worst = max(worst, np.abs(x.thrust - y.thrust).max() / cfg.t_max_n)
        methods.add(x.method)
        infeasible += not x.feasible
        saturated += bool(np.isclose(x.thrust, cfg.t_max_n, rtol=1e-9).any())
    return worst, methods, infeasible, saturated


@pytest.mark.parametrize("lam", [0.0, 0.1, 0.5])
def test_compiled_dual_simplex_equals_numpy_reference_on_seeded_wrenches(cfg, lam):
    seqs = _sequences(cfg, seed=11)
    for name, W in seqs.items():
        worst, methods, infeasible, saturated = _compare(cfg, W, smoothing=lam)
        assert worst <= 1e-12, name          # the allocator's rtol (primal tolerance / t_max)
        if name == "mixed":                  # the cases the sequence is there for did occur
            assert "fallback" in methods and infeasible > 0 and saturated > 0


def test_compiled_handover_to_highs_equals_reference(cfg):
    """max_iter = 0: every call whose warm basis is not optimal goes to HiGHS in both."""
    W = _sequences(cfg, seed=5)["walk"][:300]
    worst, methods, _, _ = _compare(cfg, W, smoothing=0.1, max_iter=0)
    assert "highs" in methods and worst <= 1e-12


def test_compiled_reset_repeats_the_sequence(cfg):
    a = Allocator(cfg, smoothing=0.2)
    W = _sequences(cfg, seed=3)["random"][:50]
    first = np.array([a.allocate(F).thrust for F in W])
    a.reset()
    again = np.array([a.allocate(F).thrust for F in W])
    assert np.array_equal(first, again)


def test_compiled_non_finite_wrench_is_a_programming_error(cfg):
    with pytest.raises(ValueError, match="finite"):
        Allocator(cfg).allocate([0, 0, np.inf, 0, 0, 0])
