"""Nonlinear CasADi models of the paper and their Jacobians: the cross-check of eq. (21) and (25).

Two symbolic models, written from the equations of motion and *not* from the linear plants:

* the relative translational dynamics of the test mass in the body frame, eq. (4), with the
  stiffness model of eq. (17) scaled by m^-1 as in eq. (20d), written for the drag-free control
  error r_c = r_sp - r_eq (Sec. 6.2);
* the rigid-body rotation, eq. (5a), with the gravity-gradient torque of eq. (7), for the
  attitude relative to the local orbital frame (LORF), which rotates at n about its x
  (cross-track) axis, parametrized by the paper's Euler angles (Sec. 3: from the LORF, z yaw
  psi, then x pitch theta, then y roll phi). The body rates follow exactly from the angles;
  eq. (24) is their first-order form.

The Jacobians at an operating point, taken by CasADi's automatic differentiation, are returned as
numpy arrays; the tests compare them with :func:`~mgrs_design.models.drag_free_matrices` and
:func:`~mgrs_design.models.attitude_matrices`. Everything here works on arrays: no files, no
printing.
"""

from __future__ import annotations

try:
    import casadi as ca
except ModuleNotFoundError:          # a broken install: one clear line, not a traceback
    raise ModuleNotFoundError("mgrs_design.models.nonlinear needs CasADi, a dependency of "
                              "mgrs-design: pip install casadi", name="casadi") from None
import numpy as np

__all__ = [
    "translational_function", "translational_jacobian",
    "attitude_function", "attitude_jacobian",
    "body_rate_function", "body_rate_jacobian",
]


# -- helpers ----------------------------------------------------------------------------------
def _skew(b):
    """Skew-symmetric form of a CasADi 3-vector (Sec. 2): skew(b) @ v = b x v."""
    return ca.vertcat(ca.horzcat(0, -b[2], b[1]),
                      ca.horzcat(b[2], 0, -b[0]),
                      ca.horzcat(-b[1], b[0], 0))


def _rot_x(a):
    """Frame rotation (direction-cosine matrix) by angle a about x: v_new = R v_old."""
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, s), ca.horzcat(0, -s, c))


def _rot_y(a):
    """Frame rotation by angle a about y."""
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, -s), ca.horzcat(0, 1, 0), ca.horzcat(s, 0, c))


def _rot_z(a):
    """Frame rotation by angle a about z."""
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, s, 0), ca.horzcat(-s, c, 0), ca.horzcat(0, 0, 1))


def _vec(value, name: str, length: int = 3) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (length,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected {length} finite numbers, found {value!r}")
    return arr


def _inertia_matrix(inertia) -> np.ndarray:
    J = np.asarray(inertia, dtype=float)
    if J.shape == (3,):
        J = np.diag(J)
    if J.shape != (3, 3) or not np.all(np.isfinite(J)):
        raise ValueError(f"inertia: expected 3 principal moments or a 3x3 matrix, found {inertia!r}")
    if not np.array_equal(J, J.T):
        raise ValueError("inertia: expected a symmetric matrix")
    if np.linalg.eigvalsh(J).min() <= 0:
        raise ValueError("inertia: expected a positive definite matrix")
    return J


# -- translational dynamics -------------------------------------------------------------------
def translational_function() -> ca.Function:
    """Symbolic relative translational dynamics of the test mass, eq. (4) with eq. (17), (20d).

    Returns
    -------
    casadi.Function
        ``r_c_ddot = f(r_c, v_c, omega, omega_dot, k_diag, u, m_inv, r_eq, bias)`` with all
        vectors 3x1 in the body frame: r_c the drag-free control error (m), v_c its body-frame
        rate (m/s), omega and omega_dot the body rate (rad/s) and angular acceleration
        (rad/s^2) relative to inertial space, k_diag the diagonal of K (s^-2), u the normalized
        input u_T = -f_cs plus every other input acceleration of eq. (21) (m/s^2), m_inv the
        factor 1 + m_p/m_s of eq. (20d), r_eq the control centre (m), bias the stiffness bias
        f_sp-bar (m/s^2).

    Notes
    -----
    With r_sp = r_c + r_eq and r_eq fixed in the body (Sec. 6.2), eq. (3) and the normalized
    eq. (2a, 2b) give the inertial relative acceleration
    m^-1 f_sp + u (differential gravity delta f_g neglected, Sec. 6.2), and eq. (4) removes the
    Euler, Coriolis and centrifugal terms:

    r_c_ddot = m^-1 (K r_c + f_sp-bar) + u
               - (omega_dot x r_sp + 2 omega x v_c + omega x (omega x r_sp)).
    """
    r_c = ca.SX.sym("r_c", 3)
    v_c = ca.SX.sym("v_c", 3)
    omega = ca.SX.sym("omega", 3)
    omega_dot = ca.SX.sym("omega_dot", 3)
    k_diag = ca.SX.sym("k_diag", 3)
    u = ca.SX.sym("u", 3)
    m_inv = ca.SX.sym("m_inv")
    r_eq = ca.SX.sym("r_eq", 3)
    bias = ca.SX.sym("bias", 3)

    r_sp = r_c + r_eq                                   # Sec. 6.2: r_c := r_sp - r_eq
    f_sp = k_diag * (r_sp - r_eq) + bias                # eq. (17), K diagonal
    accel_inertial = m_inv * f_sp + u                   # eq. (3), (20d), (20f); delta f_g ~ 0
    accel = accel_inertial - (ca.cross(omega_dot, r_sp)             # eq. (4)
                              + 2.0 * ca.cross(omega, v_c)
                              + ca.cross(omega, ca.cross(omega, r_sp)))
    return ca.Function("translational", [r_c, v_c, omega, omega_dot, k_diag, u, m_inv, r_eq, bias],
                       [accel],
                       ["r_c", "v_c", "omega", "omega_dot", "k_diag", "u", "m_inv", "r_eq", "bias"],
                       ["r_c_ddot"])


def translational_jacobian(omega, omega_dot, stiffness, m_inv: float, *, r_eq=(0.0, 0.0, 0.0),
                           bias=(0.0, 0.0, 0.0), r_c=(0.0, 0.0, 0.0), v_c=(0.0, 0.0, 0.0),
                           u=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of the nonlinear translational dynamics at an operating point.

    Parameters
    ----------
    omega, omega_dot : array_like, shape (3,)
        Body rate (rad/s) and angular acceleration (rad/s^2), held fixed.
    stiffness : array_like, shape (3,) or (3, 3)
        The diagonal of K (s^-2); a 3x3 matrix must be diagonal (eq. 17 as used in Sec. 6.2).
    m_inv : float
        1 + m_p / m_s, eq. (20d).
    r_eq, bias, r_c, v_c, u : array_like, shape (3,), optional
        Control centre (m), stiffness bias (m/s^2) and the state/input operating point.

    Returns
    -------
    A : ndarray, shape (6, 6)
        d[v_c; r_c_ddot] / d[r_c; v_c], to compare with eq. (21) in its general form.
    B : ndarray, shape (6, 3)
        d[v_c; r_c_ddot] / du.
    """
    K = np.asarray(stiffness, dtype=float)
    if K.shape == (3, 3):
        off = K - np.diag(np.diag(K))
        if np.any(off != 0.0):
            raise ValueError("stiffness: the nonlinear model takes a diagonal K (eq. 17)")
        K = np.diag(K)
    k_diag = _vec(K, "stiffness")
    f = translational_function()
    x = ca.SX.sym("x", 6)
    us = ca.SX.sym("u", 3)
    acc = f(x[:3], x[3:], _vec(omega, "omega"), _vec(omega_dot, "omega_dot"), k_diag, us,
            float(m_inv), _vec(r_eq, "r_eq"), _vec(bias, "bias"))
    xdot = ca.vertcat(x[3:], acc)
    jac = ca.Function("jacobians", [x, us], [ca.jacobian(xdot, x), ca.jacobian(xdot, us)])
    x0 = np.concatenate([_vec(r_c, "r_c"), _vec(v_c, "v_c")])
    A, B = jac(x0, _vec(u, "u"))
    return np.array(A, dtype=float), np.array(B, dtype=float)


# -- rotational dynamics ----------------------------------------------------------------------
def _attitude_symbols():
    q = ca.SX.sym("q", 3)        # [theta, phi, psi]: pitch (x), roll (y), yaw (z), Sec. 3
    qd = ca.SX.sym("qd", 3)      # their time derivatives
    n = ca.SX.sym("n")           # rate of the LORF about its x axis (the mean motion)
    theta, phi, psi = q[0], q[1], q[2]
    # Sec. 3: from the LORF rotate about z by psi, then about x by theta, then about y by phi.
    C_yx = _rot_y(phi) @ _rot_x(theta)
    C_bo = C_yx @ _rot_z(psi)                      # LORF components -> body components
    e_x = ca.DM([1.0, 0.0, 0.0])
    e_y = ca.DM([0.0, 1.0, 0.0])
    e_z = ca.DM([0.0, 0.0, 1.0])
    # Body rate relative to the LORF: the sum of the three gimbal rates, each in body axes.
    E = ca.horzcat(_rot_y(phi) @ e_x, e_y, C_yx @ e_z)   # columns for theta_dot, phi_dot, psi_dot
    omega = E @ qd + n * (C_bo @ e_x)              # plus the LORF rate n i_o; eq. (24) at 1st order
    return q, qd, n, C_bo, E, omega


def body_rate_function() -> ca.Function:
    """Exact body rate relative to inertial space from the Euler angles, eq. (24) in full.

    Returns
    -------
    casadi.Function
        ``omega = f(q, qd, n)`` with q = [theta, phi, psi] (rad), qd their rates (rad/s) and n
        the LORF rate about the cross-track axis (rad/s); omega in body axes (rad/s).
    """
    q, qd, n, _, _, omega = _attitude_symbols()
    return ca.Function("body_rate", [q, qd, n], [omega], ["q", "qd", "n"], ["omega"])


def body_rate_jacobian(n: float) -> np.ndarray:
    """d omega / d[q; qd] at zero angles and rates: the matrix of eq. (24), shape (3, 6)."""
    q, qd, ns, _, _, omega = _attitude_symbols()
    z = ca.vertcat(q, qd)
    jac = ca.Function("jacobians", [z, ns], [ca.jacobian(omega, z)])
    return np.array(jac(np.zeros(6), float(n)), dtype=float)


def attitude_function() -> ca.Function:
    """Symbolic attitude dynamics in the orbital frame: eq. (5a) with the torque of eq. (7).

    Returns
    -------
    casadi.Function
        ``x_dot = f(x, M, n, J)`` with x = [theta, phi, psi, theta_dot, phi_dot, psi_dot]
        (rad, rad/s; the state order of :func:`~mgrs_design.models.attitude_matrices`), M the
        applied torque in body axes (N m), n the mean motion (rad/s) and J the 3x3 inertia
        (kg m^2).

    Notes
    -----
    Eq. (5a), J omega_dot = M + M_gg - omega x J omega, is integrated in terms of the angles:
    omega = E(q) qd + n C(q) e_x, so omega_dot = (d omega / dq) qd + E(q) qdd and
    qdd = E^-1 (omega_dot - (d omega / dq) qd). E is singular at theta = +-90 deg (the
    gimbal lock of the z-x-y sequence). The gravity-gradient torque of eq. (7),
    3 mu / |r|^5 r x J r, is written for a circular orbit, where mu / |r|^3 = n^2 and the
    satellite position is along the LORF z (zenith) axis; the torque is even in r, so the
    zenith/nadir sign of that axis does not matter.
    """
    q, qd, n, C_bo, E, omega = _attitude_symbols()
    M = ca.SX.sym("M", 3)
    J = ca.SX.sym("J", 3, 3)
    r_hat = C_bo @ ca.DM([0.0, 0.0, 1.0])                  # unit position vector, body axes
    M_gg = 3.0 * n**2 * ca.cross(r_hat, J @ r_hat)         # eq. (7) with mu/|r|^3 = n^2
    omega_dot = ca.solve(J, M + M_gg - ca.cross(omega, J @ omega))   # eq. (5a)
    qdd = ca.solve(E, omega_dot - ca.jtimes(omega, q, qd))
    x = ca.vertcat(q, qd)
    return ca.Function("attitude", [x, M, n, J], [ca.vertcat(qd, qdd)],
                       ["x", "M", "n", "J"], ["x_dot"])


def attitude_jacobian(n: float, inertia, *, state=None, torque=None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of the nonlinear attitude dynamics at an operating point.

    Parameters
    ----------
    n : float
        Mean motion (rad/s): the LORF rate and, through mu/|r|^3 = n^2, the gravity gradient.
    inertia : array_like, shape (3,) or (3, 3)
        Principal moments [J_x, J_y, J_z] or a symmetric positive definite matrix (kg m^2).
    state : array_like, shape (6,), optional
        [theta, phi, psi, theta_dot, phi_dot, psi_dot]; defaults to the LORF-aligned zero.
    torque : array_like, shape (3,), optional
        Applied torque (N m); defaults to zero.

    Returns
    -------
    A : ndarray, shape (6, 6)
        d x_dot / d x; at the default point, compare with eq. (25).
    B : ndarray, shape (6, 3)
        d x_dot / d M.
    """
    if not (np.isfinite(n) and n >= 0):
        raise ValueError(f"n: expected a finite non-negative rate, found {n!r}")
    J = _inertia_matrix(inertia)
    f = attitude_function()
    x = ca.SX.sym("x", 6)
    M = ca.SX.sym("M", 3)
    xdot = f(x, M, float(n), ca.DM(J))
    jac = ca.Function("jacobians", [x, M], [ca.jacobian(xdot, x), ca.jacobian(xdot, M)])
    x0 = np.zeros(6) if state is None else _vec(state, "state", 6)
    m0 = np.zeros(3) if torque is None else _vec(torque, "torque")
    A, B = jac(x0, m0)
    return np.array(A, dtype=float), np.array(B, dtype=float)
