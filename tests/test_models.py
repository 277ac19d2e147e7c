"""The plants: paper figures, analytic responses, CasADi cross-check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mgrs_design.models import (attitude_matrices, drag_free_matrices, drag_free_plant,
                                pade_delay, pitch_plant, roll_yaw_plant, skew, thruster_lag)
from mgrs_design.models.nonlinear import (attitude_function, attitude_jacobian,
                                          body_rate_jacobian, translational_function,
                                          translational_jacobian)

RTOL_CROSS = 1e-9   # CasADi Jacobians equal the analytic plants to 1e-9 relative


def _assert_blocks_close(actual, expected, rtol, blocks):
    """Compare each block relative to its own size, so small blocks are not hidden by big ones.

    A block whose expected value is exactly zero must come out exactly zero.
    """
    for rows, cols in blocks:
        a, e = actual[rows, cols], expected[rows, cols]
        scale = np.linalg.norm(e)
        err = np.linalg.norm(a - e)
        assert err <= rtol * scale, (rows, cols, err, scale)


HALVES = [(slice(0, 3), slice(0, 3)), (slice(0, 3), slice(3, 6)),
          (slice(3, 6), slice(0, 3)), (slice(3, 6), slice(3, 6))]


# -- open-loop poles against the paper, Sec. 6.3 -----------------------------------------------
def test_paper_sec63_roll_yaw_open_loop_frequencies(mission):
    poles = np.linalg.eigvals(roll_yaw_plant(mission).A)
    freqs = sorted({round(abs(p.imag), 12) for p in poles})
    assert len(freqs) == 2
    assert freqs[0] == pytest.approx(0.0762e-3, rel=5e-3)
    assert freqs[1] == pytest.approx(1.032e-3, rel=5e-3)
    # Pure oscillations: real parts negligible against the modulus (rounding of eig only).
    assert np.all(np.abs(poles.real) <= 1e3 * np.finfo(float).eps * np.abs(poles))


def test_textbook_roll_yaw_characteristic_polynomial(mission):
    # det of eq. (25b, c) in s: s^4 + (4a + b + (1-a)(1-b)) n^2 s^2 + 4ab n^4
    # (the textbook gravity-gradient roll/yaw characteristic polynomial, e.g. Wie).
    c, a, b = mission.inertia.ratios
    n = mission.n
    w2 = np.roots([1.0, -(4 * a + b + (1 - a) * (1 - b)) * n**2, 4 * a * b * n**4])
    expected = np.sort(np.sqrt(w2.real))
    poles = np.linalg.eigvals(roll_yaw_plant(mission).A)
    got = np.sort(np.unique(np.round(np.abs(poles.imag), 15)))
    np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_paper_eq25a_pitch_oscillation_analytic(mission):
    c = mission.inertia.ratios[0]
    expected = math.sqrt(3.0 * c) * mission.n          # eq. (25a): theta'' + 3 n^2 c theta
    poles = np.linalg.eigvals(pitch_plant(mission).A)
    np.testing.assert_allclose(np.sort(poles.imag), [-expected, expected], rtol=1e-12)
    assert np.all(poles.real == 0.0)
    # The value docs/models.md compares with the paper's 0.23e-3 rad/s.
    assert expected == pytest.approx(0.2925e-3, rel=1e-3)


def test_paper_eq25_plant_gains(mission):
    jx, jy, jz = mission.inertia.principal_kg_m2
    assert pitch_plant(mission).dcgain() == pytest.approx(
        1.0 / (jx * 3.0 * mission.inertia.ratios[0] * mission.n**2), rel=1e-12)
    sys = roll_yaw_plant(mission)
    np.testing.assert_allclose(np.asarray(sys.B)[2:], np.diag([1 / jy, 1 / jz]), rtol=1e-15)


# -- actuators against their analytic frequency responses -----------------------------------
OMEGAS = np.logspace(-3, 3, 61)    # rad/s


def test_paper_eq15_thruster_lag_frequency_response(mission):
    tau = mission.thrusters.time_constant_s
    sys = thruster_lag(tau, 3)
    resp = np.array([sys(1j * w) for w in OMEGAS])               # (n_w, 3, 3)
    expected = 1.0 / (1.0 + 1j * OMEGAS * tau)
    for i in range(3):
        np.testing.assert_allclose(resp[:, i, i], expected, rtol=1e-12)
    off = resp.copy()
    for i in range(3):
        off[:, i, i] = 0.0
    assert np.all(off == 0.0)


@pytest.mark.parametrize("which", ["drag_free_s", "attitude_s"])
def test_textbook_first_order_pade_frequency_response(mission, which):
    T = getattr(mission.delays, which)
    sys = pade_delay(T)
    resp = np.array([complex(np.squeeze(sys(1j * w))) for w in OMEGAS])
    expected = (1.0 - 1j * OMEGAS * T / 2.0) / (1.0 + 1j * OMEGAS * T / 2.0)
    np.testing.assert_allclose(resp, expected, rtol=1e-12)
    np.testing.assert_allclose(np.abs(resp), 1.0, rtol=1e-12)     # all-pass
    # Phase -2 atan(w T / 2) = -w T + (w T)^3 / 12 - ...: the delay to third order.
    np.testing.assert_allclose(np.angle(resp), -2.0 * np.arctan(OMEGAS * T / 2.0), rtol=1e-12)
    low = OMEGAS * T < 0.1
    err = np.angle(resp[low]) + OMEGAS[low] * T
    # The next term, -(w T)^5 / 80, is 0.15 (w T)^2 of this one: below 1.5e-3 for w T < 0.1.
    np.testing.assert_allclose(err, (OMEGAS[low] * T) ** 3 / 12.0, rtol=0.2 * 0.1**2)


def test_actuators_refuse_nonpositive_parameters():
    with pytest.raises(ValueError):
        thruster_lag(0.0)
    with pytest.raises(ValueError):
        pade_delay(-0.1)


# -- drag-free plant, eq. (21) ---------------------------------------------------------------
def test_paper_eq21_nominal_structure(mission):
    A, B, C, D = drag_free_matrices(mission.omega_bar, np.zeros(3),
                                    mission.stiffness.k_design, mission.masses.m_inv)
    n, m_inv, k = mission.n, mission.masses.m_inv, 1e-6
    # Omega_bar^2 for omega_bar = [n, 0, 0] is diag(0, -n^2, -n^2) (Sec. 2, 6.2).
    np.testing.assert_allclose(np.diag(A[3:, :3]), [m_inv * k, m_inv * k + n**2, m_inv * k + n**2],
                               rtol=1e-14)
    np.testing.assert_array_equal(A[3:, 3:], -2.0 * skew([n, 0, 0]))
    sys = drag_free_plant(mission)
    assert list(sys.input_labels) == ["u_Tx", "u_Ty", "u_Tz"]
    assert list(sys.output_labels) == ["r_cx", "r_cy", "r_cz"]
    np.testing.assert_array_equal(np.asarray(sys.A), A)


def test_analytic_eq21_nominal_poles(mission):
    # With omega_bar = [n, 0, 0] and K = k I: x has s = +-sqrt(m^-1 k); the y-z block
    # det[(s^2 - m^-1 k - n^2) I + 2 n s J2] = 0 gives s = +-sqrt(m^-1 k) +- j n.
    k = mission.masses.m_inv * mission.stiffness.k_design_s2[0]
    assert mission.stiffness.k_design_s2 == (mission.stiffness.k_design_s2[0],) * 3
    n, r = mission.n, math.sqrt(k)
    expected = np.array([r, -r, r + 1j * n, r - 1j * n, -r + 1j * n, -r - 1j * n])
    poles = np.linalg.eigvals(drag_free_plant(mission).A)
    for p in expected:
        assert np.min(np.abs(poles - p)) <= 1e-9 * abs(p)


def _monte_carlo_points(mission, rng, count):
    mc = mission.monte_carlo
    for _ in range(count):
        omega = mission.omega_bar + rng.uniform(-mc.omega_deviation_rad_s,
                                                mc.omega_deviation_rad_s, 3)
        omega_dot = rng.uniform(-mc.omega_dot_rad_s2, mc.omega_dot_rad_s2, 3)
        k = rng.uniform(*mc.stiffness_s2, 3)
        yield omega, omega_dot, k


def test_casadi_eq4_jacobian_equals_eq21_nominal(mission):
    s = mission.stiffness
    args = (mission.omega_bar, np.zeros(3), np.diag(s.k_design), mission.masses.m_inv)
    A, B = translational_jacobian(*args, r_eq=s.r_eq_m, bias=s.bias_m_s2)
    A21, B21, _, _ = drag_free_matrices(*args)
    _assert_blocks_close(A, A21, RTOL_CROSS, HALVES)
    np.testing.assert_array_equal(B, B21)


def test_casadi_eq4_jacobian_equals_eq21_at_monte_carlo_points(mission, rng):
    s = mission.stiffness
    for omega, omega_dot, k in _monte_carlo_points(mission, rng, 5):
        # An off-nominal operating point too: the model is affine in the state, the Jacobian
        # must not depend on it.
        x0 = rng.normal(scale=1e-7, size=6)
        A, B = translational_jacobian(omega, omega_dot, k, mission.masses.m_inv,
                                      r_eq=s.r_eq_m, bias=s.bias_m_s2, r_c=x0[:3], v_c=x0[3:])
        A21, B21, _, _ = drag_free_matrices(omega, omega_dot, k, mission.masses.m_inv)
        _assert_blocks_close(A, A21, RTOL_CROSS, HALVES)
        np.testing.assert_array_equal(B, B21)


def test_paper_sec63_delta_f_eq_expansion(mission, rng):
    # At r_c = 0, v_c = 0, u = 0 the nonlinear model gives m^-1 f_sp-bar + delta f_eq, and the
    # paper expands delta f_eq (eq. 20a) for r_eq = [1.5e-2, 0, 0] m in Sec. 6.3.
    f = translational_function()
    s = mission.stiffness
    assert s.r_eq_m == (0.015, 0.0, 0.0)
    for omega, omega_dot, k in _monte_carlo_points(mission, rng, 5):
        wx, wy, wz = omega
        dwx, dwy, dwz = omega_dot
        df_eq = (-1.5 * np.array([0.0, 1e-2 * dwz, -1e-2 * dwy])
                 - 1.5 * np.array([-1e-2 * (wy**2 + wz**2), 1e-2 * wx * wy, 1e-2 * wx * wz]))
        expected = mission.masses.m_inv * np.array(s.bias_m_s2) + df_eq
        got = np.array(f(np.zeros(3), np.zeros(3), omega, omega_dot, k, np.zeros(3),
                         mission.masses.m_inv, s.r_eq_m, s.bias_m_s2)).ravel()
        np.testing.assert_allclose(got, expected, rtol=1e-12,
                                   atol=1e-12 * np.abs(expected).max())


# -- attitude plant, eq. (24), (25) -----------------------------------------------------------
def test_paper_eq24_body_rate_first_order(mission):
    n = mission.n
    expected = np.array([[0, 0, 0, 1, 0, 0],
                         [0, 0, -n, 0, 1, 0],       # omega_y = phi_dot - n psi
                         [0, n, 0, 0, 0, 1]])       # omega_z = psi_dot + n phi
    np.testing.assert_allclose(body_rate_jacobian(n), expected, rtol=1e-15, atol=0.0)


def test_casadi_eq5a_jacobian_equals_eq25_nominal(mission):
    J = mission.inertia.principal_kg_m2
    A, B = attitude_jacobian(mission.n, J)
    A25, B25, _, _ = attitude_matrices(mission.n, J)
    _assert_blocks_close(A, A25, RTOL_CROSS, HALVES)
    # The gravity-gradient entries one by one (each is a different ratio c, a, b).
    for i, j in [(3, 0), (4, 1), (5, 2), (4, 5), (5, 4)]:
        assert A[i, j] == pytest.approx(A25[i, j], rel=RTOL_CROSS)
    np.testing.assert_allclose(B, B25, rtol=1e-14)


def test_casadi_eq5a_jacobian_equals_eq25_random_inertia(rng):
    # Eq. (25) holds for any principal inertia and orbit rate, not only the mission's.
    for _ in range(5):
        J = rng.uniform(4.0, 8.0, 3)          # any two in [4, 8] sum above the third
        n = rng.uniform(0.5e-3, 1.5e-3)
        A, B = attitude_jacobian(n, J)
        A25, B25, _, _ = attitude_matrices(n, J)
        _assert_blocks_close(A, A25, RTOL_CROSS, HALVES)
        np.testing.assert_allclose(B, B25, rtol=1e-14)


def test_casadi_lorf_alignment_is_an_equilibrium(mission):
    # Sec. 3, 6.3: aligned with the LORF and spinning at n about x, no torque is needed.
    f = attitude_function()
    xdot = np.array(f(np.zeros(6), np.zeros(3), mission.n,
                      np.diag(mission.inertia.principal_kg_m2))).ravel()
    assert np.all(xdot == 0.0)


def test_casadi_attitude_inertially_fixed_limit(mission):
    # Sec. 3: n = 0 is the inertially fixed mode; the plant is three double integrators.
    J = mission.inertia.principal_kg_m2
    A, B = attitude_jacobian(0.0, J)
    expected = np.zeros((6, 6))
    expected[:3, 3:] = np.eye(3)
    np.testing.assert_array_equal(A, expected)


def test_nonlinear_inputs_are_checked(mission):
    with pytest.raises(ValueError):
        attitude_jacobian(mission.n, [1.0, 2.0])
    with pytest.raises(ValueError):
        attitude_jacobian(mission.n, [1.0, -2.0, 2.0])
    with pytest.raises(ValueError):
        translational_jacobian([0, 0], np.zeros(3), np.ones(3), 1.0)
    with pytest.raises(ValueError):
        translational_jacobian(np.zeros(3), np.zeros(3), np.ones((3, 3)), 1.0)
