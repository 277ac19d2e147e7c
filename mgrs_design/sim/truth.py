"""The simulator's own truth model (Sec. 4, 6.2, 6.3), on plain arrays.

Written independently of :mod:`mgrs_design.models` (the design models) so that the validation
simulation does not share code with the synthesis.

Attitude
    State ``s = [theta, phi, psi, dw_x, dw_y, dw_z]``: the Euler angles of the body with respect
    to the local orbital frame (LORF) in the paper's order (yaw psi about z, then pitch theta
    about x, then roll phi about y, Sec. 3) and the deviation ``dw = omega - [n, 0, 0]`` of the
    inertial body rate from the LORF rate ``n`` (the Keplerian mean motion of the truth orbit,
    not the design value). The nonlinear dynamics are the Euler equation, eq. (5a), with the
    gravity-gradient torque of eq. (7) and the exact Euler-angle kinematics.

Translation
    State ``x = [r_c, r_c_dot]`` in the body frame: eq. (19) with the Coriolis and centrifugal
    terms of eq. (20b), ``delta f_eq`` of eq. (20a), the stiffness of eq. (17)/(20d) with the
    mission's ``K_em + K_gg`` (not the conservative design ``K``) and the bias, and the
    differential (tidal) gravity ``delta f_g`` of eq. (20c) that the paper neglects for design.

Integration uses the exact (matrix-exponential) zero-order-hold discretization of the linear
parts; the small nonlinear and time-varying remainders are evaluated once per controller step
and held over it (see :func:`attitude_remainder`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

__all__ = [
    "orbit_rate", "skew3", "dcm_body_from_lorf", "attitude_linear", "attitude_rhs",
    "attitude_remainder", "AttitudeRemainder", "body_rate", "attitude_omega_dot", "translational_linear",
    "tidal_gradient_lorf", "with_first_order_lag", "zoh", "TranslationCoupling",
]


def orbit_rate(mu: float, radius: float) -> float:
    """Keplerian mean motion sqrt(mu / a^3) of the circular truth orbit (rad/s)."""
    return math.sqrt(mu / radius**3)


def skew3(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices of vectors ``v`` with shape (..., 3) -> (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def dcm_body_from_lorf(theta, phi, psi) -> np.ndarray:
    """Direction-cosine matrices ``R_BO`` (vectors in LORF -> body), shape (..., 3, 3).

    Rotation order of Sec. 3: yaw ``psi`` about z, pitch ``theta`` about x, roll ``phi`` about y,
    ``R_BO = R_y(phi) R_x(theta) R_z(psi)`` with frame (passive) rotations.
    """
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(phi), np.sin(phi)
    cs, ss = np.cos(psi), np.sin(psi)
    shape = np.broadcast(ct, cp, cs).shape
    R = np.empty(shape + (3, 3))
    # R_y(phi) R_x(theta) R_z(psi), multiplied out
    R[..., 0, 0] = cp * cs - sp * st * ss
    R[..., 0, 1] = cp * ss + sp * st * cs
    R[..., 0, 2] = -sp * ct
    R[..., 1, 0] = -ct * ss
    R[..., 1, 1] = ct * cs
    R[..., 1, 2] = st
    R[..., 2, 0] = sp * cs + cp * st * ss
    R[..., 2, 1] = sp * ss - cp * st * cs
    R[..., 2, 2] = cp * ct
    return R


def attitude_linear(n: float, inertia) -> tuple[np.ndarray, np.ndarray]:
    """Linearization of :func:`attitude_rhs` about the LORF-aligned equilibrium.

    Derived by hand from eq. (5a), (7) and the kinematics (the derivation is in
    ``docs/validation.md``); in the angles it is eq. (25a-c). Checked against a finite-difference
    Jacobian of the nonlinear model in the tests.

    Parameters
    ----------
    n : float
        LORF rate (rad/s).
    inertia : array_like, shape (3,)
        Principal moments ``[J_x, J_y, J_z]`` (kg m^2).

    Returns
    -------
    A : ndarray, shape (6, 6)
    B : ndarray, shape (6, 3)
        Input: body torque ``M`` (N m).
    """
    jx, jy, jz = (float(v) for v in inertia)
    A = np.zeros((6, 6))
    # kinematics: theta' = dw_x, phi' = dw_y + n psi, psi' = dw_z - n phi  (eq. 24 inverted)
    A[0, 3] = 1.0
    A[1, 4] = 1.0
    A[1, 2] = n
    A[2, 5] = 1.0
    A[2, 1] = -n
    # Euler equation (5a) with gravity gradient (7), first order
    A[3, 0] = -3.0 * n**2 * (jy - jz) / jx
    A[4, 1] = -3.0 * n**2 * (jx - jz) / jy
    A[4, 5] = -n * (jx - jz) / jy
    A[5, 4] = -n * (jy - jx) / jz
    B = np.zeros((6, 3))
    B[3:, :] = np.diag([1.0 / jx, 1.0 / jy, 1.0 / jz])
    return A, B


def body_rate(s: np.ndarray, n: float) -> np.ndarray:
    """Inertial body rate ``omega = [n, 0, 0] + dw`` for states of shape (..., 6)."""
    w = np.array(s[..., 3:6], dtype=float, copy=True)
    w[..., 0] += n
    return w


def attitude_omega_dot(s: np.ndarray, torque: np.ndarray, n: float, inertia) -> np.ndarray:
    """Eq. (5a) with eq. (7): ``omega_dot = J^-1 (M + M_gg - omega x J omega)``, vectorized.

    Parameters
    ----------
    s : ndarray, shape (..., 6)
        Attitude states.
    torque : ndarray, shape (..., 3)
        Applied body torque other than gravity gradient (N m).
    """
    J = np.asarray(inertia, dtype=float)
    s = np.asarray(s, dtype=float)
    R = dcm_body_from_lorf(s[..., 0], s[..., 1], s[..., 2])
    rhat = R[..., :, 2]                                   # nadir/zenith axis in body
    m_gg = 3.0 * n**2 * np.cross(rhat, J * rhat)          # eq. (7), r x I r / |r|^5 * 3 mu
    w = body_rate(s, n)
    return (np.asarray(torque, dtype=float) + m_gg - np.cross(w, J * w)) / J


def attitude_rhs(s: np.ndarray, torque: np.ndarray, n: float, inertia) -> np.ndarray:
    """The nonlinear attitude dynamics ``s' = f(s, M)`` (vectorized over leading axes)."""
    s = np.asarray(s, dtype=float)
    theta, phi = s[..., 0], s[..., 1]
    R = dcm_body_from_lorf(theta, phi, s[..., 2])
    w = body_rate(s, n)
    w_rel = w - n * R[..., :, 0]                          # omega_B/O = omega - R_BO omega_O
    p, q, r = w_rel[..., 0], w_rel[..., 1], w_rel[..., 2]
    cph, sph = np.cos(phi), np.sin(phi)
    psi_dot = (cph * r - sph * p) / np.cos(theta)
    theta_dot = cph * p + sph * r
    phi_dot = q - np.sin(theta) * psi_dot
    out = np.empty(s.shape)
    out[..., 0], out[..., 1], out[..., 2] = theta_dot, phi_dot, psi_dot
    out[..., 3:] = attitude_omega_dot(s, torque, n, inertia)
    return out


def attitude_remainder(s, n: float, inertia, A=None) -> list[float]:
    """Nonlinear remainder ``f(s, 0) - A s`` of the attitude dynamics (torque enters linearly).

    ``A`` is :func:`attitude_linear` (its nine non-zero entries are used; ``None`` rebuilds
    it). Scalar arithmetic on Python floats, one state at a time (called once per controller
    step): faster than NumPy for six numbers. Same mathematics as :func:`attitude_rhs`.
    """
    if A is None:
        A = attitude_linear(n, inertia)[0]
    A = np.asarray(A) if not isinstance(A, np.ndarray) else A
    th, ph, ps, wx, wy, wz = s
    jx, jy, jz = inertia
    ct, st = math.cos(th), math.sin(th)
    cp, sp = math.cos(ph), math.sin(ph)
    cs, ss = math.cos(ps), math.sin(ps)
    r00 = cp * cs - sp * st * ss
    r10 = -ct * ss
    r20 = sp * cs + cp * st * ss
    r02, r12, r22 = -sp * ct, st, cp * ct
    ox = n + wx
    p = ox - n * r00
    q = wy - n * r10
    r = wz - n * r20
    psi_dot = (cp * r - sp * p) / ct
    theta_dot = cp * p + sp * r
    phi_dot = q - st * psi_dot
    k = 3.0 * n * n
    mx = k * (r12 * jz * r22 - r22 * jy * r12) - (wy * jz * wz - wz * jy * wy)
    my = k * (r22 * jx * r02 - r02 * jz * r22) - (wz * jx * ox - ox * jz * wz)
    mz = k * (r02 * jy * r12 - r12 * jx * r02) - (ox * jy * wy - wy * jx * ox)
    return [theta_dot - A[0, 3] * wx,
            phi_dot - (A[1, 4] * wy + A[1, 2] * ps),
            psi_dot - (A[2, 5] * wz + A[2, 1] * ph),
            mx / jx - A[3, 0] * th,
            my / jy - (A[4, 1] * ph + A[4, 5] * wz),
            mz / jz - A[5, 4] * wy]


class AttitudeRemainder:
    """:func:`attitude_remainder` with the constants bound once (the per-step hot path).

    Parameters
    ----------
    n : float
        LORF rate (rad/s).
    inertia : array_like, shape (3,)
        Principal moments (kg m^2).
    """

    def __init__(self, n: float, inertia):
        A = attitude_linear(n, inertia)[0]
        if np.count_nonzero(A) != 9:       # the structure __call__ relies on
            raise ValueError("AttitudeRemainder: unexpected structure of attitude_linear")
        self.n = float(n)
        self.inertia = tuple(float(v) for v in inertia)
        self._a = (A[1, 2], A[2, 1], A[3, 0], A[4, 1], A[4, 5], A[5, 4])

    def __call__(self, s) -> list[float]:
        th, ph, ps, wx, wy, wz = s
        jx, jy, jz = self.inertia
        n = self.n
        a12, a21, a30, a41, a45, a54 = self._a
        ct, st = math.cos(th), math.sin(th)
        cp, sp = math.cos(ph), math.sin(ph)
        cs, ss = math.cos(ps), math.sin(ps)
        r00 = cp * cs - sp * st * ss
        r20 = sp * cs + cp * st * ss
        r02, r22 = -sp * ct, cp * ct
        ox = n + wx
        p = ox - n * r00
        r = wz - n * r20
        psi_dot = (cp * r - sp * p) / ct
        k = 3.0 * n * n
        return [cp * p + sp * r - wx,
                n * ct * ss - st * psi_dot - a12 * ps,
                psi_dot - wz - a21 * ph,
                (k * st * r22 * (jz - jy) - wy * wz * (jz - jy)) / jx - a30 * th,
                (k * r22 * r02 * (jx - jz) - wz * ox * (jx - jz)) / jy - a41 * ph - a45 * wz,
                (k * r02 * st * (jy - jx) - ox * wy * (jy - jx)) / jz - a54 * wy]


def tidal_gradient_lorf(n: float) -> np.ndarray:
    """Newtonian gravity gradient ``(mu / a^3)(3 r r^T - I)`` in the LORF (z radial), s^-2."""
    return n**2 * np.diag([-1.0, -1.0, 2.0])


def translational_linear(n: float, stiffness, m_inv: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear part of eq. (19) about ``omega = [n, 0, 0]`` with tidal gravity, body = LORF.

    ``r_c'' = (m^-1 K + G - Omega^2) r_c - 2 Omega r_c' + input``, where ``G`` is
    :func:`tidal_gradient_lorf` (eq. 20c, kept in the truth model).

    Returns
    -------
    A : ndarray, shape (6, 6)
    B : ndarray, shape (6, 3)
        Input: an acceleration on ``r_c`` (m/s^2).
    """
    K = np.diag(np.asarray(stiffness, dtype=float))
    W = skew3(np.array([n, 0.0, 0.0]))
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = m_inv * K + tidal_gradient_lorf(n) - W @ W      # eq. (20b, c, d)
    A[3:, 3:] = -2.0 * W                                         # eq. (20b) Coriolis
    B = np.vstack([np.zeros((3, 3)), np.eye(3)])
    return A, B


def with_first_order_lag(A: np.ndarray, B: np.ndarray, tau: float):
    """Append first-order actuator lags ``l' = (u - l) / tau`` (eq. 15) on every input of B.

    Returns ``(A_aug, B_cmd, B_direct)``: the state is ``[x; l]``, ``B_cmd`` takes the commands
    through the lag, ``B_direct`` adds inputs directly at the lag's output (disturbances).
    """
    nx, nu = B.shape
    Aa = np.zeros((nx + nu, nx + nu))
    Aa[:nx, :nx] = A
    Aa[:nx, nx:] = B
    Aa[nx:, nx:] = -np.eye(nu) / tau
    Bc = np.zeros((nx + nu, nu))
    Bc[nx:, :] = np.eye(nu) / tau
    Bd = np.zeros((nx + nu, nu))
    Bd[:nx, :] = B
    return Aa, Bc, Bd


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization ``(e^{A dt}, int_0^dt e^{A t} dt B)``."""
    nx, nu = B.shape
    M = np.zeros((nx + nu, nx + nu))
    M[:nx, :nx] = A * dt
    M[:nx, nx:] = B * dt
    E = expm(M)
    return E[:nx, :nx], E[:nx, nx:]


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


class TranslationCoupling:
    """What the attitude puts into eq. (19)-(20) at one step, in scalar arithmetic.

    ``__call__(s, torque, r, v, f_lorf)`` returns ``(a, f_body)``: ``a`` the acceleration on
    ``r_c`` from the time-varying part of eq. (19)-(20) beyond the nominal linear model
    (:func:`translational_linear`): ``-omega_dot x r - (omega x (omega x r) - Omega_0^2 r)
    + (T_B - T_0) r - 2 (omega - omega_0) x v`` plus ``delta f_eq`` of eq. (20a) and the tidal
    term ``T_B r_eq`` (eq. 20c), with ``omega_dot`` from eq. (5a) and (7) under ``torque``;
    ``f_body`` the LORF force ``f_lorf`` rotated into the body. Same mathematics as the
    vectorized :func:`dcm_body_from_lorf`, :func:`attitude_omega_dot` and
    :func:`tidal_gradient_lorf` (compared in the tests); Python floats because it runs once
    per step on three-vectors.
    """

    def __init__(self, n: float, inertia, r_eq):
        self.n = float(n)
        self.J = tuple(float(v) for v in inertia)
        self.r_eq = tuple(float(v) for v in r_eq)

    def __call__(self, s, torque, r, v, f_lorf):
        n = self.n
        jx, jy, jz = self.J
        th, ph, ps, wx, wy, wz = s
        ct, st = math.cos(th), math.sin(th)
        cp, sp = math.cos(ph), math.sin(ph)
        cs, ss = math.cos(ps), math.sin(ps)
        R = ((cp * cs - sp * st * ss, cp * ss + sp * st * cs, -sp * ct),
             (-ct * ss, ct * cs, st),
             (sp * cs + cp * st * ss, sp * ss - cp * st * cs, cp * ct))
        rh = (R[0][2], R[1][2], R[2][2])
        om = (n + wx, wy, wz)
        k = 3.0 * n * n
        mgg = _cross(rh, (jx * rh[0], jy * rh[1], jz * rh[2]))
        gyro = _cross(om, (jx * om[0], jy * om[1], jz * om[2]))
        omd = ((torque[0] + k * mgg[0] - gyro[0]) / jx, (torque[1] + k * mgg[1] - gyro[1]) / jy,
               (torque[2] + k * mgg[2] - gyro[2]) / jz)
        n2 = n * n

        def tidal(x):       # (T_B - T_0) x and T_B x with T_B = R T_0 R^T
            q = (R[0][0] * x[0] + R[1][0] * x[1] + R[2][0] * x[2],
                 R[0][1] * x[0] + R[1][1] * x[1] + R[2][1] * x[2],
                 R[0][2] * x[0] + R[1][2] * x[1] + R[2][2] * x[2])
            t = (-n2 * q[0], -n2 * q[1], 2.0 * n2 * q[2])
            return tuple(R[i][0] * t[0] + R[i][1] * t[1] + R[i][2] * t[2] for i in range(3))

        a1 = _cross(omd, r)
        a2 = _cross(om, _cross(om, r))
        # Omega_0^2 r with Omega_0 = [n, 0, 0]: (0, -n^2 r_y, -n^2 r_z)
        w0r = (0.0, -n2 * r[1], -n2 * r[2])
        tb = tidal(r)
        t0r = (-n2 * r[0], -n2 * r[1], 2.0 * n2 * r[2])
        dv = _cross((wx, wy, wz), v)
        re = self.r_eq
        e1 = _cross(omd, re)
        e2 = _cross(om, _cross(om, re))
        te = tidal(re)
        a = tuple(-a1[i] - (a2[i] - w0r[i]) + (tb[i] - t0r[i]) - 2.0 * dv[i]
                  - (e1[i] + e2[i]) + te[i] for i in range(3))
        fb = tuple(R[i][0] * f_lorf[0] + R[i][1] * f_lorf[1] + R[i][2] * f_lorf[2]
                   for i in range(3))
        return a, fb
