"""Thruster geometry, feasibility LPs and layout optimization (paper App. 11.2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from mgrs_design.thrusters import (box_vertices, configuration_matrix,
                                   configuration_matrix_from_arrays, feasibility_report,
                                   load_geometry, optimize_layout, row_l1_norms, smallest_t_max,
                                   vertex_allocations)
from mgrs_design.thrusters.geometry import plume_leaves_body, surface_distance


@pytest.fixture(scope="module")
def geometry():
    return load_geometry("weights/thrusters.toml")


@pytest.fixture(scope="module")
def A(geometry):
    return configuration_matrix(geometry)


@pytest.fixture(scope="module")
def box(mission):
    return mission.envelope.lower, mission.envelope.upper


def linprog_t_max(A, lower, upper, t_min):
    """Independent solver: the stacked LP of App. 11.2 written out for scipy's HiGHS."""
    import scipy.sparse as sp
    V = box_vertices(lower, upper)
    nv, n = V.shape[0], A.shape[1]
    # Scale to O(1) numbers: thrust in uN-like units of the box, torque over a 0.3 m arm.
    fs, ls = np.abs(V[:, :3]).max(), 0.3
    S = np.r_[np.full(3, fs), np.full(3, fs * ls)]
    As = A * (fs / S)[:, None]
    Vs = V / S
    c = np.zeros(nv * n + 1)
    c[-1] = 1.0
    A_eq = sp.hstack([sp.kron(sp.eye(nv), As), sp.csr_matrix((6 * nv, 1))])
    A_ub = sp.hstack([sp.eye(nv * n), -np.ones((nv * n, 1))])
    r = linprog(c, A_ub=A_ub, b_ub=np.zeros(nv * n), A_eq=A_eq, b_eq=Vs.reshape(-1),
                bounds=[(t_min / fs, None)] * (nv * n) + [(0, None)], method="highs")
    assert r.status == 0
    return r.fun * fs


# -- geometry ----------------------------------------------------------------------------------
def test_app112_configuration_matrix_single_thruster_analytic():
    """Column of one thruster at r = (a, b, c) firing along +x: force -x, torque r x (-x)."""
    a, b, c = 0.3, 0.2, 0.1
    col = configuration_matrix_from_arrays([[a, b, c]], [[2.0, 0.0, 0.0]])[:, 0]
    np.testing.assert_allclose(col, [-1.0, 0.0, 0.0, 0.0, -c, b], rtol=0, atol=1e-15)


def test_configuration_matrix_torque_is_moment_about_centre_of_mass():
    """Moving the centre of mass by delta changes the torque rows by -delta x force."""
    rng = np.random.default_rng(1)
    P, D, delta = rng.normal(size=(9, 3)), rng.normal(size=(9, 3)), rng.normal(size=3)
    A0 = configuration_matrix_from_arrays(P, D)
    A1 = configuration_matrix_from_arrays(P, D, delta)
    np.testing.assert_allclose(A1[3:], A0[3:] - np.cross(delta, A0[:3].T).T, atol=1e-14)


def test_row_l1_norms_of_hand_layout_analytic(A):
    """Force rows of the hand layout (weights/thrusters.toml), summed by hand.

    x: A1, B1 (1 each) + C1 cos 20 deg; y: A2, B2, C2 + C1 sin 20 deg; z: A3, B3, C3.
    """
    c20, s20 = math.cos(math.radians(20)), math.sin(math.radians(20))
    np.testing.assert_allclose(row_l1_norms(A)[:3], [2 + c20, 3 + s20, 3.0], rtol=1e-12)
    assert row_l1_norms(A).shape == (6,)


def test_surface_distance_and_plume_checks():
    h = np.array([0.335, 0.286, 0.275])
    assert surface_distance([0.335, 0.0, 0.0], h) == pytest.approx(0.0, abs=1e-15)
    assert surface_distance([0.0, 0.0, 0.0], h) == pytest.approx(-0.275)
    assert surface_distance([0.435, 0.0, 0.0], h) == pytest.approx(0.1)
    corner = h * [1, -1, 1]
    assert plume_leaves_body(corner, [1, 1, -1], h)          # leaves through +x
    assert not plume_leaves_body(corner, [-1, 1, -1], h)     # into the body on every face
    assert not plume_leaves_body([0.335, 0, 0], [-1, 0.1, 0], h)


# -- feasibility -------------------------------------------------------------------------------
def test_app112_all_64_vertices_feasible_within_paper_55uN(A, box, mission):
    """App. 11.2: OPT feasible at every vertex with T_max <= 55 uN (the paper's figure)."""
    rep = feasibility_report(A, *box, mission.thrusters.min_thrust_n,
                             mission.thrusters.max_thrust_n)
    assert rep.vertices_total == 64
    assert rep.vertices_feasible == 64
    assert rep.t_max_n <= 55e-6


def test_smallest_t_max_matches_scipy_linprog(A, box, mission):
    """The cvxpy LP against the same LP assembled by hand for scipy's HiGHS."""
    t_min = mission.thrusters.min_thrust_n
    t_cvx, T = smallest_t_max(A, *box, t_min)
    assert t_cvx == pytest.approx(linprog_t_max(A, *box, t_min), rel=1e-7)
    V = box_vertices(*box)
    np.testing.assert_allclose(T @ A.T, V, atol=1e-9 * np.abs(V).max())
    assert T.min() >= t_min * (1 - 1e-6) and T.max() <= t_cvx * (1 + 1e-6)


def test_smallest_t_max_is_tight(A, box, mission):
    """Just below the LP's t_max some vertex fails OPT; at it every vertex passes."""
    t_min = mission.thrusters.min_thrust_n
    t_max, _ = smallest_t_max(A, *box, t_min)
    ok_at, _, _ = vertex_allocations(A, *box, t_min, t_max * (1 + 1e-6))
    ok_below, _, _ = vertex_allocations(A, *box, t_min, t_max * (1 - 1e-3))
    assert ok_at.all()
    assert not ok_below.all()


def test_smallest_t_max_independent_of_units(A, box, mission):
    """Forces in uN and lengths in mm give the same t_max (in uN)."""
    t_min = mission.thrusters.min_thrust_n
    t_si, _ = smallest_t_max(A, *box, t_min)
    k_f, k_l = 1e6, 1e3                       # N -> uN, m -> mm
    A_u = A.copy()
    A_u[3:] *= k_l                            # N m / N -> N mm / N
    lo, hi = (np.asarray(x) * np.r_[np.full(3, k_f), np.full(3, k_f * k_l)] for x in box)
    t_u, _ = smallest_t_max(A_u, lo, hi, t_min * k_f)
    assert t_u == pytest.approx(t_si * k_f, rel=1e-9)


def test_hand_layout_cant_of_c1_is_what_brings_t_max_under_55uN(geometry, box, mission):
    """docs/thrusters.md: fully axis-aligned (C1 straight along -x) the layout needs > 55 uN."""
    from dataclasses import replace
    t_min = mission.thrusters.min_thrust_n
    C = geometry.clusters[2]
    aligned = replace(C, plume_directions=((-1.0, 0.0, 0.0),) + C.plume_directions[1:])
    g0 = replace(geometry, clusters=geometry.clusters[:2] + (aligned,))
    t_aligned, _ = smallest_t_max(configuration_matrix(g0), *box, t_min)
    t_hand, _ = smallest_t_max(configuration_matrix(geometry), *box, t_min)
    assert t_aligned > 55e-6 >= t_hand


def test_box_vertices_order_and_count(box):
    V = box_vertices(*box)
    assert V.shape == (64, 6)
    assert len({tuple(v) for v in V}) == 64
    np.testing.assert_array_equal(V[0], box[0])
    np.testing.assert_array_equal(V[-1], box[1])


# -- layout optimization (CasADi + IPOPT) ------------------------------------------------------
def test_layout_optimization_improves_hand_layout_certified_by_lp(geometry, box, mission):
    """IPOPT lowers the smallest T_max; the LP re-solved on the new A certifies the figure."""
    t_min = mission.thrusters.min_thrust_n
    res = optimize_layout(geometry, *box, t_min, max_iter=300)
    assert res.t_max_n < res.t_max_start_n
    t_check, _ = smallest_t_max(configuration_matrix(res.geometry), *box, t_min)
    assert t_check == pytest.approx(res.t_max_n, rel=1e-9)
    D = res.geometry.plumes
    np.testing.assert_allclose(np.linalg.norm(D, axis=1), 1.0, rtol=1e-12)
    half = res.geometry.half_size
    for p, d in zip(res.geometry.positions, D):
        assert plume_leaves_body(p, d, half, rtol=1e-6)


def test_layout_optimization_with_positions_stays_on_the_body(geometry, box, mission):
    """Cluster C moved to the middle of its vertical edge; IPOPT may slide it along the edge."""
    from dataclasses import replace
    C = geometry.clusters[2]
    g = replace(geometry, clusters=geometry.clusters[:2]
                + (replace(C, position_m=(-0.335, 0.286, 0.0)),))
    t_min = mission.thrusters.min_thrust_n
    res = optimize_layout(g, *box, t_min, move_positions=True, max_iter=300)
    assert res.t_max_n <= res.t_max_start_n
    t_check, _ = smallest_t_max(configuration_matrix(res.geometry), *box, t_min)
    assert t_check == pytest.approx(res.t_max_n, rel=1e-9)
    half = res.geometry.half_size
    for cl in res.geometry.clusters:
        assert surface_distance(cl.position_m, half) == pytest.approx(0.0, abs=1e-9)
    pC = res.geometry.clusters[2].position_m
    assert pC[0] == -0.335 and pC[1] == 0.286 and -0.275 <= pC[2] <= 0.275
