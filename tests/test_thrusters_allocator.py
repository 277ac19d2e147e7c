"""The warm-started l1 allocator (paper Sec. 7 and App. 11.2, problem OPT)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from mgrs_design.thrusters import (Allocator, box_vertices, load_thruster_config,
                                   vertex_allocations)


@pytest.fixture(scope="module")
def cfg():
    return load_thruster_config("weights/thrusters.toml", "weights/mission.toml")


def weighted(cfg, r):
    """Residual per axis relative to the half-width of the envelope on that axis."""
    return r / (0.5 * (cfg.envelope_upper - cfg.envelope_lower))


def check_sequence(cfg, wrenches, smoothing):
    alloc = Allocator(cfg, smoothing=smoothing)
    worst_eq = 0.0
    for F in wrenches:
        res = alloc.allocate(F)
        assert res.feasible and res.thrust.shape == (9,) and res.achieved.shape == (6,)
        err = np.abs(weighted(cfg, cfg.matrix @ res.thrust - F)).max()
        worst_eq = max(worst_eq, err / np.abs(weighted(cfg, F)).max())
        assert res.thrust.min() >= cfg.t_min_n * (1 - 1e-12)
        assert res.thrust.max() <= cfg.t_max_n * (1 + 1e-12)
    assert worst_eq <= 1e-9      # exact allocation: A T = F to 1e-9 relative


def random_wrenches(cfg, count, seed):
    return np.random.default_rng(seed).uniform(cfg.envelope_lower, cfg.envelope_upper,
                                               size=(count, 6))


def test_random_wrenches_exact_and_within_bounds(cfg):
    """2,000 seeded random wrenches inside the box (10,000 in the next test)."""
    check_sequence(cfg, random_wrenches(cfg, 2000, 20261213), smoothing=0.1)


def test_10000_random_wrenches_exact_and_within_bounds(cfg):
    """10,000 seeded wrenches, with and without smoothing."""
    check_sequence(cfg, random_wrenches(cfg, 10_000, 4), smoothing=0.1)
    check_sequence(cfg, random_wrenches(cfg, 10_000, 5), smoothing=0.0)


def test_objective_agrees_with_cvxpy(cfg):
    """Smoothed objective against cvxpy (HiGHS) on the same T_prev, over a seeded sequence."""
    import cvxpy as cp
    lam = 0.3
    alloc = Allocator(cfg, smoothing=lam)
    fs = cfg.t_max_n
    T = cp.Variable(9)
    F = cp.Parameter(6)
    Tp = cp.Parameter(9)
    S = np.r_[np.full(3, fs), np.full(3, fs * 0.3)]       # O(1) rows for the solver
    prob = cp.Problem(cp.Minimize(cp.sum(T) + lam * cp.norm1(T - Tp)),
                      [(cfg.matrix * (fs / S)[:, None]) @ T == F,
                       T >= cfg.t_min_n / fs, T <= 1.0])
    t_prev = np.full(9, cfg.t_min_n)
    for W in random_wrenches(cfg, 25, 7):
        res = alloc.allocate(W)
        F.value, Tp.value = W / S, t_prev / fs
        prob.solve(solver="HIGHS")
        ours = (res.thrust.sum() + lam * np.abs(res.thrust - t_prev).sum()) / fs
        assert ours == pytest.approx(prob.value, rel=1e-9, abs=1e-12)
        t_prev = res.thrust


def test_first_call_after_reset_is_problem_opt_at_vertices(cfg):
    """After reset() the smoothing term is ||T||_1 - n t_min: the call solves OPT exactly."""
    ok, _, obj = vertex_allocations(cfg.matrix, cfg.envelope_lower, cfg.envelope_upper,
                                    cfg.t_min_n, cfg.t_max_n)
    assert ok.all()
    alloc = Allocator(cfg, smoothing=0.5)
    for k, v in enumerate(box_vertices(cfg.envelope_lower, cfg.envelope_upper)[::4]):
        alloc.reset()
        res = alloc.allocate(v)
        assert res.feasible
        assert res.thrust.sum() == pytest.approx(obj[4 * k], rel=1e-9)


def test_outside_box_returns_flagged_closest_wrench(cfg):
    """A command far outside the achievable set: fallback, flag, bounds, no exception."""
    alloc = Allocator(cfg, smoothing=0.1)
    F = 10.0 * cfg.envelope_lower                    # -300 uN cross-track, etc.
    res = alloc.allocate(F)
    assert res.feasible is False and res.method == "fallback"
    assert cfg.t_min_n * (1 - 1e-12) <= res.thrust.min()
    assert res.thrust.max() <= cfg.t_max_n * (1 + 1e-12)
    np.testing.assert_allclose(res.achieved, cfg.matrix @ res.thrust, rtol=1e-12)
    # Independent check of "closest": weighted-l1 residual LP for scipy's HiGHS.
    n, half = 9, 0.5 * (cfg.envelope_upper - cfg.envelope_lower)
    Aw = cfg.matrix * cfg.t_max_n / half[:, None]        # thrust in units of t_max
    I6 = np.eye(6)
    r = linprog(np.r_[np.zeros(n), np.ones(12)], A_eq=np.hstack([Aw, I6, -I6]),
                b_eq=F / half, bounds=[(cfg.t_min_n / cfg.t_max_n, 1.0)] * n + [(0, None)] * 12,
                method="highs")
    assert r.status == 0
    ours = np.abs(weighted(cfg, res.achieved - F)).sum()
    assert ours == pytest.approx(r.fun, rel=1e-6)
    # The next in-box command is exact again.
    back = alloc.allocate(0.5 * (cfg.envelope_lower + cfg.envelope_upper))
    assert back.feasible


def test_flag_refers_to_achievable_set_not_box(cfg):
    """Slightly outside the box but still achievable (T_max margin): exact and feasible."""
    alloc = Allocator(cfg)
    F = cfg.envelope_upper * np.r_[1.02, 0, 0, 0, 0, 0]
    res = alloc.allocate(F)
    assert res.feasible and res.method in ("dual-simplex", "highs")
    np.testing.assert_allclose(res.achieved, F, atol=1e-9 * np.abs(F).max())


def reference_cost(cfg, F, t_prev, lam):
    """Independent LP for scipy's HiGHS: min sum T + lam sum s, s >= |T - t_prev|, A T = F."""
    n, fs = 9, cfg.t_max_n
    S = np.r_[np.full(3, fs), np.full(3, fs * 0.3)]
    I = np.eye(n)
    r = linprog(np.r_[np.ones(n), np.full(n, lam)],
                A_ub=np.block([[I, -I], [-I, -I]]), b_ub=np.r_[t_prev, -t_prev] / fs,
                A_eq=np.hstack([cfg.matrix * (fs / S)[:, None], np.zeros((6, n))]), b_eq=F / S,
                bounds=[(cfg.t_min_n / fs, 1.0)] * n + [(0, None)] * n, method="highs")
    assert r.status == 0
    return r.fun


def test_iteration_bound_hands_over_to_highs(cfg):
    """max_iter = 0 refuses every pivot: HiGHS answers those calls, with the optimal cost."""
    lam = 0.1
    alloc = Allocator(cfg, smoothing=lam, max_iter=0)
    methods = set()
    t_prev = np.full(9, cfg.t_min_n)
    for F in random_wrenches(cfg, 60, 11):
        res = alloc.allocate(F)
        methods.add(res.method)
        assert res.feasible
        ours = (res.thrust.sum() + lam * np.abs(res.thrust - t_prev).sum()) / cfg.t_max_n
        assert ours == pytest.approx(reference_cost(cfg, F, t_prev, lam), rel=1e-7)
        np.testing.assert_allclose(cfg.matrix @ res.thrust, F, atol=1e-9 * np.abs(F).max())
        t_prev = res.thrust
    assert {"highs", "dual-simplex"} <= methods


def test_reset_repeats_the_sequence(cfg):
    alloc = Allocator(cfg, smoothing=0.2)
    W = random_wrenches(cfg, 20, 3)
    first = [alloc.allocate(F).thrust for F in W]
    alloc.reset()
    again = [alloc.allocate(F).thrust for F in W]
    np.testing.assert_array_equal(np.array(first), np.array(again))


def test_non_finite_wrench_is_a_programming_error(cfg):
    with pytest.raises(ValueError):
        Allocator(cfg).allocate([np.nan, 0, 0, 0, 0, 0])


def test_allocation_independent_of_units(cfg):
    """Thrust in uN, lengths in mm: the same allocation, scaled (no unit-dependent tolerance)."""
    from mgrs_design.thrusters import ThrusterConfig
    k_f, k_l = 1e6, 1e3
    row = np.r_[np.full(3, k_f), np.full(3, k_f * k_l)]
    A_u = cfg.matrix * np.r_[np.ones(3), np.full(3, k_l)][:, None]
    cfg_u = ThrusterConfig(A_u, cfg.t_min_n * k_f, cfg.t_max_n * k_f, cfg.envelope_lower * row,
                           cfg.envelope_upper * row)
    a, b = Allocator(cfg, smoothing=0.2), Allocator(cfg_u, smoothing=0.2)
    for F in random_wrenches(cfg, 50, 9):
        ra, rb = a.allocate(F), b.allocate(F * row)
        np.testing.assert_allclose(rb.thrust, ra.thrust * k_f, rtol=1e-9,
                                   atol=1e-9 * cfg.t_max_n * k_f)


def test_warm_start_needs_few_pivots_on_a_smooth_command(cfg):
    """A 10 Hz controller's command changes little per call: the kept basis is mostly optimal."""
    rng = np.random.default_rng(12)
    lo, hi = cfg.envelope_lower, cfg.envelope_upper
    x = 0.5 * (lo + hi)
    alloc = Allocator(cfg, smoothing=0.1)
    pivots = []
    for _ in range(500):
        x = np.clip(x + rng.normal(scale=0.01 * (hi - lo)), lo, hi)
        res = alloc.allocate(x)
        assert res.method == "dual-simplex"
        pivots.append(res.iterations)
    assert np.mean(pivots) < 1.0
