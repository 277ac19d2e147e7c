"""Noise budget of the drag-free loop: each source's share of the r_c and residual ASDs.

As LISA Pathfinder's closed-loop noise model does, every source is projected through the closed
loop in the frequency domain, and the same split is measured in the simulation by switching
the sources on one at a time (``docs/validation.md``, "Noise budget"). Everything comes from the
artifacts (the controllers' ``controller.discrete`` matrices, read by :mod:`.artifacts`), the
simulator's own linearized truth (:mod:`.truth`) and the truth spectra
(``weights/truth.toml``); nothing from the synthesis code.

Projection (steady state, linear)
    Translation at the drag-free step ``T_d``: ``x+ = Phi_t x + G_c u + G_d d``, ``r = C x``,
    ``u = K_df(z) (r + n_doss)`` give ``r = S (P_u K_df n + P_d d + P_u e_u)`` with
    ``S = (I - P_u K_df)^-1``, ``P_u = C (zI - Phi_t)^-1 G_c``, ``P_d = C (zI - Phi_t)^-1 G_d``.
    Attitude at its own step ``T_a`` (the pitch and roll/yaw controllers, the plant
    discretized at ``T_a``): ``x_a = M (Q_u K_a n_att + Q_w w + Q_u e_m)``; the attitude puts
    ``a_c = L_x x_a + L_tau w`` (the linearization of
    :class:`~.truth.TranslationCoupling`: ``delta f_eq`` of eq. 20a, tidal and inertial terms)
    into ``d``. The two rates are joined at the same physical frequency, which is exact in the
    band (below 1 Hz, the attitude Nyquist frequency is 2.5 Hz). Residual acceleration
    ``f_dp + K r_c``: the stiffness ``K`` of the truth is the route by which every source but
    ``f_dp`` reaches it (the "stiffness coupling").

Sources (:data:`SOURCES`)
    ``thruster`` (per-thruster coloured noise, force and torque), ``quantization`` (thrust,
    force and torque command quanta, white with ``q^2 / 12``), ``doss``, ``attitude_sensor``
    (through ``delta f_eq``), ``direct`` (``f_dp``), and the environment terms ``drag``
    (with its aerodynamic torque), ``srp`` (through the eclipses, with its torque), ``erp``,
    ``magnetic``. Noise sources are projected from their truth ASDs; the deterministic
    environment records are projected by multiplying their (zero-padded) Fourier transform by
    the closed-loop response, which equals the loop's linear response from rest.

Estimator
    Welch (Hamming window, 50 % overlap, segments of ``segment_s`` seconds, mean removed) on
    the settled record, averaged in PSD over logarithmic bins (:func:`~.spectra.log_binned_asd`);
    the projection is averaged over the same Welch frequencies. Each bin's estimate of a
    Gaussian source is a scaled chi-square with :func:`~.spectra.welch_dof` degrees of freedom,
    which sizes the agreement test (:func:`agreement_false_fail`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import noise as _noise
from .environment import TruthEnvironment
from .runner import SimOptions, WELCH_OVERLAP, WELCH_WINDOW, simulate
from .spectra import band_mask, log_binned_asd, welch_dof
from .truth import (TranslationCoupling, attitude_linear, orbit_rate, translational_linear,
                    with_first_order_lag, zoh)

__all__ = ["SOURCES", "NOISE_SOURCES", "ENVIRONMENT_SOURCES", "BudgetEstimator", "isolate",
           "project", "measure", "agreement", "agreement_false_fail", "coupling_jacobian"]

NOISE_SOURCES = ("thruster", "quantization", "doss", "attitude_sensor", "direct")
ENVIRONMENT_SOURCES = ("drag", "srp", "erp", "magnetic")
SOURCES = NOISE_SOURCES + ENVIRONMENT_SOURCES
"""Every source of the budget, in the order of the figures."""

_NOISE_FIELDS = {"thruster": "thruster_floor_n_rthz", "doss": "doss_floor_m_rthz",
                 "attitude_sensor": "attitude_sensor_rad_rthz", "direct": "direct_asd_m_s2_rthz"}
_ENV_FIELDS = {"drag": ("drag_mean_n",), "srp": ("srp_n",), "erp": ("erp_radial_n",),
               "magnetic": ("magnetic_torque_max_nm",)}


def isolate(truth, source: str | None):
    """The truth with every budget source off but ``source`` (None: all off).

    Returns ``(truth, quantize)``: quantization is switched through
    :class:`~.runner.SimOptions` ``quantize``. The static terms (bias, ``r_eq``, thruster
    scale-factor and misalignment errors, stiffness) stay: they are not sources but the plant.
    """
    if source is not None and source not in SOURCES:
        raise ValueError(f"isolate: expected a source in {list(SOURCES)}, found {source!r}")
    kw = {f: 0.0 for name, f in _NOISE_FIELDS.items() if name != source}
    for name, fields in _ENV_FIELDS.items():
        if name != source:
            kw.update({f: 0.0 for f in fields})
    return replace(truth, **kw), source == "quantization"


@dataclass(frozen=True)
class BudgetEstimator:
    """Welch + logarithmic bins of the budget (module notes).

    Parameters
    ----------
    fs : float
        Sample rate (Hz).
    segment_s : float
        Welch segment length (s); its inverse is the frequency resolution.
    per_decade : int
        Logarithmic bins per decade.
    oversample : int
        Refinement of the frequency grid on which the projection's expected estimate is taken
        (:meth:`expected`).
    """

    fs: float
    segment_s: float = 100.0
    per_decade: int = 5
    oversample: int = 8

    def layout(self, n: int) -> tuple[int, int, int]:
        """``(nperseg, noverlap, segments)`` for a record of ``n`` samples."""
        nperseg = int(round(self.segment_s * self.fs))
        if nperseg < 8 or nperseg > n:
            raise ValueError(f"BudgetEstimator: a {self.segment_s:g} s segment does not fit a "
                             f"record of {n / self.fs:g} s")
        noverlap = int(round(WELCH_OVERLAP * nperseg))
        return nperseg, noverlap, 1 + (n - nperseg) // (nperseg - noverlap)

    def frequencies(self, n: int) -> np.ndarray:
        nperseg = self.layout(n)[0]
        return np.fft.rfftfreq(nperseg, 1.0 / self.fs)

    def measured(self, x: np.ndarray):
        """Log-binned ASD of the columns of ``x``: ``(f_centre, asd, counts)``."""
        from scipy.signal import welch
        nperseg, noverlap, _ = self.layout(x.shape[0])
        f, p = welch(x, fs=self.fs, window=WELCH_WINDOW, nperseg=nperseg, noverlap=noverlap,
                     detrend="constant", scaling="density", axis=0)
        fc, asd, counts, _ = log_binned_asd(f, np.sqrt(p), per_decade=self.per_decade)
        return fc, asd, counts

    def binned(self, f: np.ndarray, psd: np.ndarray):
        """A PSD given at the Welch frequencies ``f``, averaged the same way: ASD per bin."""
        fc, asd, counts, _ = log_binned_asd(f, np.sqrt(psd), per_decade=self.per_decade)
        return fc, asd, counts

    def fine_grid(self, n: int) -> np.ndarray:
        """Frequencies (Hz, 0 .. fs/2) ``oversample`` times finer than the Welch grid, on which
        :meth:`expected` takes the true one-sided PSD."""
        nperseg = self.layout(n)[0]
        return np.fft.rfftfreq(nperseg * self.oversample, 1.0 / self.fs)

    def expected(self, n: int, psd_fine: np.ndarray, *, mean_bins: int = 16) -> np.ndarray:
        """Expectation of the Welch estimate at the Welch frequencies for a Gaussian process
        of one-sided PSD ``psd_fine`` (on :meth:`fine_grid`, columns independent).

        Each segment's estimate is ``|sum_t g_k(t) x_t|^2`` with ``g_k = h e^{-i w_k t} - c_k``
        (the window ``h`` and the removed mean, ``c_k`` its Fourier coefficient), so its
        expectation is ``int S(f) |G_k(f)|^2 df`` (Percival & Walden 1993, Sec. 6.3, with the
        mean removal): leakage and all. ``mean_bins`` lowest Welch bins take the mean removal
        into account; above them ``c_k`` is below the window's sidelobes and the plain
        convolution with ``|H|^2`` is used.
        """
        from scipy.signal import get_window
        nperseg = self.layout(n)[0]
        over = self.oversample
        nf = nperseg * over
        h = np.asarray(get_window(WELCH_WINDOW, nperseg), dtype=float)
        norm = nf * np.sum(h * h)
        Hf = np.fft.fft(h, nf)
        psd_fine = np.asarray(psd_fine, dtype=float).reshape(len(psd_fine), -1)
        # two-sided PSD on the full circle of nf points: S(|f|) / 2
        mirror = psd_fine[-2:0:-1] if nf % 2 == 0 else psd_fine[-1:0:-1]
        full = np.concatenate([psd_fine, mirror], axis=0) / 2.0
        kern = np.abs(Hf) ** 2 / norm
        # circular convolution by FFT, sampled at the Welch grid (every over-th fine point)
        conv = np.fft.ifft(np.fft.fft(full, axis=0) * np.fft.fft(kern)[:, None], axis=0).real
        out = 2.0 * conv[::over][: nperseg // 2 + 1]
        R = np.fft.fft(np.ones(nperseg), nf)
        m = np.arange(nf)
        for k in range(min(mean_bins, nperseg // 2 + 1)):
            c = Hf[(k * over) % nf] / nperseg
            G = Hf[(m + k * over) % nf] - c * R
            out[k] = 2.0 * (np.abs(G) ** 2 / norm) @ full
        return out

    def dof(self, n: int, counts) -> np.ndarray:
        nperseg, noverlap, segments = self.layout(n)
        return np.atleast_1d(welch_dof(nperseg, noverlap, segments, window=WELCH_WINDOW,
                                       n_bins=counts))


# -- frequency responses -------------------------------------------------------------------------
def _frd(A, B, C, D, z) -> np.ndarray:
    """``C (zI - A)^-1 B + D`` at the points ``z``: shape ``(len(z), ny, nu)``."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (A, B, C, D))
    nx = A.shape[0]
    if nx == 0:
        return np.broadcast_to(D, (len(z),) + D.shape).astype(complex)
    M = z[:, None, None] * np.eye(nx) - A
    X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (len(z),) + B.shape))
    return C @ X + D


def _resolvent(Phi, G, z) -> np.ndarray:
    """``(zI - Phi)^-1 G`` at the points ``z``: shape ``(len(z), nx, nu)``."""
    nx = Phi.shape[0]
    M = z[:, None, None] * np.eye(nx) - Phi
    return np.linalg.solve(M, np.broadcast_to(G.astype(complex), (len(z),) + G.shape))


def coupling_jacobian(n: float, inertia, r_eq, *, step: float = 1e-6):
    """Linearization of :class:`~.truth.TranslationCoupling` about the LORF-aligned rest state.

    Central differences (exact for the quadratic terms; the trigonometric remainder is
    ``O(step^2)`` relative) in the attitude state ``s`` (6) and the torque (3).

    Returns
    -------
    L_s : ndarray, shape (3, 6)
        m/s^2 per rad and per rad/s.
    L_tau : ndarray, shape (3, 3)
        m/s^2 per N m.
    """
    cpl = TranslationCoupling(n, inertia, r_eq)
    zero3 = [0.0, 0.0, 0.0]

    def a(s, tau):
        return np.array(cpl(list(s), list(tau), zero3, zero3, zero3)[0])
    L = np.zeros((3, 9))
    for j in range(9):
        e = np.zeros(9)
        e[j] = step
        L[:, j] = (a(e[:6], e[6:]) - a(-e[:6], -e[6:])) / (2.0 * step)
    return L[:, :6], L[:, 6:]


class _Loops:
    """Closed-loop frequency responses of the truth with the artifact controllers."""

    def __init__(self, mission, truth, controllers, true_matrix, f, config_matrix=None):
        c_df, c_p, c_ry = controllers["drag_free"], controllers["pitch"], controllers["roll_yaw"]
        for c in (c_df, c_p, c_ry):
            if c.matrices is None:
                raise ValueError("budget: the projection needs the controllers' matrices "
                                 "(controller json)")
        dt_d, dt_a = c_df.dt, c_p.dt
        self.m_s = mission.masses.satellite_kg
        n = orbit_rate(mission.orbit.earth_mu_m3_s2, mission.orbit.radius_m)
        J = np.asarray(mission.inertia.principal_kg_m2, dtype=float)
        tau = mission.thrusters.time_constant_s
        self.k = np.asarray(truth.stiffness_s2, dtype=float)
        self.A = np.asarray(true_matrix, dtype=float)
        zd = np.exp(2j * np.pi * f * dt_d)
        za = np.exp(2j * np.pi * f * dt_a)
        eye3 = np.eye(3)
        # translation
        A6t, B6t = translational_linear(n, self.k, mission.masses.m_inv)
        At, Bc, Bd = with_first_order_lag(A6t, B6t, tau)
        Phi, Gam = zoh(At, np.hstack([Bc, Bd]), dt_d)
        Cr = np.hstack([eye3, np.zeros((3, 6))])
        Pu = Cr @ _resolvent(Phi, Gam[:, :3], zd)
        Pd = Cr @ _resolvent(Phi, Gam[:, 3:], zd)
        Kd = _frd(*c_df.matrices, zd)
        S = np.linalg.inv(eye3 - Pu @ Kd)
        self.r_from_n = S @ Pu @ Kd           # DOSS noise (m) -> r_c
        self.r_from_d = S @ Pd                # acceleration on r_c (m/s^2) -> r_c
        self.r_from_u = S @ Pu                # command-side acceleration error -> r_c
        # attitude, at its own step
        A6, B6 = attitude_linear(n, J)
        Aa, Bac, Bad = with_first_order_lag(A6, B6, tau)
        Phi_a, Gam_a = zoh(Aa, np.hstack([Bac, Bad]), dt_a)
        Qu = _resolvent(Phi_a, Gam_a[:, :3], za)
        Qw = _resolvent(Phi_a, Gam_a[:, 3:], za)
        Ka = np.zeros((len(f), 3, 3), dtype=complex)
        Ka[:, :1, :1] = _frd(*c_p.matrices, za)
        Ka[:, 1:, 1:] = _frd(*c_ry.matrices, za)
        Ca = np.hstack([eye3, np.zeros((3, 6))])
        M = np.linalg.inv(np.eye(9) - Qu @ Ka @ Ca)
        L_s, L_tau = coupling_jacobian(n, J, truth.r_eq_m)
        Lx = np.hstack([L_s, L_tau])          # the lag state is the realized command torque
        self.ac_from_natt = Lx @ M @ Qu @ Ka
        self.ac_from_w = Lx @ M @ Qw + L_tau
        self.ac_from_m = Lx @ M @ Qu
        # commanded torque, and its leak into force through the thrusters' errors: the
        # allocator meets A_nom T = w, so the realized wrench is w + (A_true - A_nom) T; the
        # thrusts' small-signal map is taken as the minimum-norm dT = pinv(A_nom) dw
        self.m_from_natt = Ka @ Ca @ M @ Qu @ Ka + Ka
        self.m_from_w = Ka @ Ca @ M @ Qw
        self.m_from_e = Ka @ Ca @ M @ Qu + np.eye(3)
        A_nom = self.A if config_matrix is None else np.asarray(config_matrix, dtype=float)
        E = (self.A - A_nom) @ np.linalg.pinv(A_nom)
        self.r_from_m = self.r_from_u @ (-E[:3, 3:] / self.m_s)   # torque command -> r_c

    def torque(self):
        """r_c per unit of torque disturbance ``w`` (N m): through delta f_eq and through the
        commanded torque's leak into force."""
        return self.r_from_d @ self.ac_from_w + self.r_from_m @ self.m_from_w

    def wrench_direct(self):
        """r_c per unit of each thruster's noise (at the lag's output): ``(F, 3, n)``."""
        AF, AT = self.A[:3], self.A[3:]
        return self.r_from_d @ (-AF / self.m_s) + self.torque() @ AT

    def wrench_command(self):
        """r_c per unit of each thruster's command-side error (quantization)."""
        AF, AT = self.A[:3], self.A[3:]
        return self.r_from_u @ (-AF / self.m_s) + self.torque_command() @ AT

    def torque_command(self):
        """r_c per unit of command-side torque error (quantization)."""
        return self.r_from_d @ self.ac_from_m + self.r_from_m @ self.m_from_e

    def residual(self, H_r, direct: bool = False):
        """Residual acceleration response ``K r_c`` (+ the input itself for ``f_dp``)."""
        out = self.k[None, :, None] * H_r
        if direct:
            out = out + np.eye(3)[None]
        return out


def _power(H, psd):
    """Output PSD ``sum_j |H_ij|^2 S_j``: H ``(F, 3, J)``, psd ``(F, J)`` -> ``(F, 3)``."""
    return np.einsum("fij,fj->fi", np.abs(H) ** 2, psd)


def project(mission, truth, controllers, config_matrix, true_matrix, estimator: BudgetEstimator,
            n: int, *, settle_index: int = 0, sources=SOURCES) -> dict:
    """Projected contribution of each source, log-binned like the measurement.

    Parameters
    ----------
    n : int
        Samples of the simulated record (the environment records are built on its time grid).
    settle_index : int
        First sample the estimator uses (the measured record's settle cut).

    Returns
    -------
    dict
        ``f_hz`` (bin centres), ``counts``, and per source ``{"rc": (B, 3), "residual":
        (B, 3)}`` ASDs.
    """
    fs = estimator.fs
    dt_a = controllers["pitch"].dt
    m = n - settle_index
    f = estimator.frequencies(m)
    ff = estimator.fine_grid(m)
    fpos = ff.copy()
    fpos[0] = 0.5 * ff[1]                 # the DC point (inside the window's main lobe only)
    L = _Loops(mission, truth, controllers, true_matrix, fpos, config_matrix)
    n_thr = L.A.shape[1]
    ones = np.ones((len(ff), 1))
    out = {}
    env_loops = None
    for src in sources:
        if src in ENVIRONMENT_SOURCES:
            if env_loops is None:      # one closed loop on the record's FFT grid for all terms
                fr = np.fft.rfftfreq(2 * n, 1.0 / fs)
                fr[0] = fr[1] * 1e-3   # DC: the loops' static gains at a near-zero frequency
                env_loops = _Loops(mission, truth, controllers, true_matrix, fr, config_matrix)
            out[src] = _project_environment(mission, truth, env_loops, estimator, n,
                                            settle_index, src)
            continue
        if src == "thruster":
            H = L.wrench_direct()
            psd = ones * _noise.corner_rise_asd(truth.thruster_floor_n_rthz,
                                                truth.thruster_corner_hz,
                                                truth.thruster_rise_exponent)(fpos)[:, None] ** 2
            psd = np.repeat(psd, n_thr, axis=1)
            H_res = L.residual(H)
        elif src == "quantization":
            q_t, q_tau = mission.thrusters.resolution_n, mission.thrusters.torque_resolution_nm
            # thrusts; commanded force (the drag-free command, in acceleration); commanded torque
            H = np.concatenate([L.wrench_command(), L.r_from_u / L.m_s,
                                L.torque_command()], axis=2)
            psd = ones * np.concatenate([np.full(n_thr, q_t**2 / (6 * fs)),
                                         np.full(3, q_t**2 / (6 * fs)),
                                         np.full(3, q_tau**2 / 6 * dt_a)])[None, :]
            H_res = L.residual(H)
        elif src == "doss":
            H = L.r_from_n
            psd = np.repeat(_noise.corner_rise_asd(truth.doss_floor_m_rthz, truth.doss_corner_hz,
                                                   truth.doss_rise_exponent)(fpos)[:, None] ** 2,
                            3, axis=1)
            H_res = L.residual(H)
        elif src == "attitude_sensor":
            H = L.r_from_d @ L.ac_from_natt + L.r_from_m @ L.m_from_natt
            psd = np.full((len(ff), 3), truth.attitude_sensor_rad_rthz ** 2)
            H_res = L.residual(H)
        elif src == "direct":
            H = L.r_from_d
            psd = np.full((len(ff), 3), truth.direct_asd_m_s2_rthz ** 2)
            H_res = L.residual(H, direct=True)
        else:
            raise ValueError(f"project: unknown source {src!r}")
        _, rc, counts = estimator.binned(f, estimator.expected(m, _power(H, psd)))
        fc, res, _ = estimator.binned(f, estimator.expected(m, _power(H_res, psd)))
        out[src] = {"rc": rc, "residual": res}
    fc, _, counts = estimator.binned(f, np.ones((len(f), 1)))
    out["f_hz"], out["counts"] = fc, counts
    return out


def _project_environment(mission, truth, L, estimator, n, settle_index, src):
    """One environment term through the closed loop: the record's zero-padded FFT times the
    closed-loop response (the loop's linear response from rest), then the estimator."""
    tr, _ = isolate(truth, src)
    fs = estimator.fs
    w_n = orbit_rate(mission.orbit.earth_mu_m3_s2, mission.orbit.radius_m)
    t = np.arange(n) / fs
    env = TruthEnvironment(tr)
    f_env, m_env = env.forces_lorf(t, w_n), env.torques_body(t, w_n)
    m_s = mission.masses.satellite_kg
    nfft = 2 * n
    Fd = np.fft.rfft(-f_env / m_s, n=nfft, axis=0)
    Fw = np.fft.rfft(m_env, n=nfft, axis=0)
    R = (np.einsum("fij,fj->fi", L.r_from_d, Fd)
         + np.einsum("fij,fj->fi", L.torque(), Fw))
    r = np.fft.irfft(R, n=nfft, axis=0)[:n]
    x = r[settle_index:]
    _, rc, _ = estimator.measured(x)
    _, res, _ = estimator.measured(x * L.k)
    return {"rc": rc, "residual": res}


def measure(mission, truth, controllers, config_matrix, true_matrix, allocator, *, hours: float,
            seed: int, settle_fraction: float, estimator: BudgetEstimator,
            sources=SOURCES, progress=None) -> dict:
    """The same split measured: one simulation per source with every other source off, and
    one with all on (``"total"``). Returns per run ``{"rc", "residual"}`` log-binned ASDs and
    ``n``, ``settle_index``."""
    out = {}
    runs = [s for s in sources if s != "quantization"] + ["total"]
    if "quantization" in sources:
        runs.append("unquantized")
    series = {}
    for i, src in enumerate(runs):
        if src in ("total", "unquantized"):
            tr, quantize = truth, src == "total"
        else:
            tr, quantize = isolate(truth, src)
        opt = SimOptions(hours=hours, seed=seed, settle_fraction=settle_fraction,
                         quantize=quantize)
        res = simulate(mission, tr, controllers, config_matrix, true_matrix=true_matrix,
                       options=opt, allocator=allocator)
        if res.diverged:
            raise RuntimeError(f"budget: the run with {src} diverged: {res.diverged}")
        k0 = res.extra["settle_index"]
        series[src] = (res.r_c[k0:], res.residual[k0:])
        out["n"], out["settle_index"] = res.r_c.shape[0], k0
        if progress:
            progress(i + 1, len(runs), src)
    if "quantization" in sources:
        # quantization on top of every other source (its rounding is white only when the
        # commands span many quanta): the paired runs differ by the quantization's share alone
        tot, unq = series["total"], series.pop("unquantized")
        series["quantization"] = (tot[0] - unq[0], tot[1] - unq[1])
    for src, (rc, resid) in series.items():
        fc, a_rc, counts = estimator.measured(rc)
        _, a_res, _ = estimator.measured(resid)
        out[src] = {"rc": a_rc, "residual": a_res}
        out["f_hz"], out["counts"] = fc, counts
    return out


def agreement(projected: dict, measured: dict, band, requirement: dict, *,
              floor_fraction: float = 1e-2, sources=SOURCES) -> dict:
    """Largest in-band disagreement (dB, in ASD: ``20 log10``) per source and output.

    Bins where the projected contribution is below ``floor_fraction`` of the requirement are
    reported as not compared (a contribution 40 dB under the requirement plays no part in the
    budget; there the simulation's own small nonlinearities, rotations of the environment
    forces and the allocator's switching, are of the same size).

    Returns
    -------
    dict
        ``{source: {output: {"max_db": ..., "frequency_hz": ..., "compared_bins": ...}}}``.
    """
    fc = projected["f_hz"]
    inb = band_mask(fc, band)
    out = {}
    for src in sources:
        out[src] = {}
        for key in ("rc", "residual"):
            p, m = projected[src][key][inb], measured[src][key][inb]
            use = p >= floor_fraction * requirement[key]
            if not use.any():
                out[src][key] = {"max_db": None, "frequency_hz": None, "compared_bins": 0}
                continue
            with np.errstate(divide="ignore"):
                db = np.where(use, np.abs(20.0 * np.log10(m / p)), 0.0)
            b, a = np.unravel_index(int(np.argmax(db)), db.shape)
            out[src][key] = {"max_db": float(db[b, a]), "frequency_hz": float(fc[inb][b]),
                             "compared_bins": int(use.sum())}
    return out


def agreement_false_fail(estimator: BudgetEstimator, n: int, band, *, limit_db: float = 3.0,
                         axes: int = 3) -> float:
    """Probability that a Gaussian source's measured budget differs from its exact spectrum by
    more than ``limit_db`` in some in-band bin of ``axes`` axes (union bound): each bin is
    ``chi2_nu / nu`` with :meth:`BudgetEstimator.dof`."""
    from scipy.stats import chi2
    fc, _, counts = estimator.binned(estimator.frequencies(n), np.ones((n, 1))[:len(
        estimator.frequencies(n))])
    inb = band_mask(fc, band)
    nu = estimator.dof(n, counts[inb])
    g = 10.0 ** (limit_db / 10.0)
    p = chi2.cdf(nu / g, nu) + chi2.sf(nu * g, nu)
    return float(min(1.0, axes * np.sum(p)))


def run_budget(mission, truth, controllers, config_matrix, true_matrix, allocator, *,
               hours: float = 1.0, seed: int = 0, settle_fraction: float = 0.125,
               estimator: BudgetEstimator | None = None, sources=SOURCES,
               limit_db: float = 3.0, progress=None) -> dict:
    """Project and measure the budget; return a JSON-ready report (SI units).

    Keys: ``estimator`` (its name and settings), ``f_hz``, ``band_hz``, ``requirement``
    (``rc`` m/rtHz, ``residual`` m/s^2/rtHz), ``projected`` and ``measured`` (source ->
    output -> per-bin, per-axis ASD), ``measured["total"]``, ``projected_total``,
    ``in_band_max`` (source -> output -> per-axis maxima, projected and measured),
    ``agreement`` (:func:`agreement`), ``agreement_limit_db``, ``agreed`` (every compared
    bin within the limit) and ``false_fail_probability`` of that test for Gaussian sources.
    """
    est = estimator or BudgetEstimator(1.0 / controllers["drag_free"].dt)
    meas = measure(mission, truth, controllers, config_matrix, true_matrix, allocator,
                   hours=hours, seed=seed, settle_fraction=settle_fraction, estimator=est,
                   sources=sources, progress=progress)
    n, k0 = meas["n"], meas["settle_index"]
    proj = project(mission, truth, controllers, config_matrix, true_matrix, est, n,
                   settle_index=k0, sources=sources)
    band = list(mission.requirements.band_hz)
    req = {"rc": mission.requirements.control_error_m_rthz,
           "residual": mission.requirements.residual_acceleration_m_s2_rthz}
    ag = agreement(proj, meas, band, req, sources=sources)
    fc = proj["f_hz"]
    inb = band_mask(fc, band)
    total = {k: np.sqrt(sum(proj[s][k] ** 2 for s in sources)) for k in ("rc", "residual")}

    def lst(a):
        return np.asarray(a).tolist()
    n_gauss = sum(1 for s in sources if s in NOISE_SOURCES)
    p_ff = agreement_false_fail(est, n - k0, band, limit_db=limit_db)
    return {
        "estimator": {"name": "Welch (Hamming, 50 % overlap, mean removed), log-binned in PSD",
                      "segment_s": est.segment_s, "per_decade": est.per_decade,
                      "settle_fraction": settle_fraction, "hours": hours, "seed": seed},
        "f_hz": lst(fc), "band_hz": band, "requirement": req, "sources": list(sources),
        "projected": {s: {k: lst(proj[s][k]) for k in ("rc", "residual")} for s in sources},
        "measured": {s: {k: lst(meas[s][k]) for k in ("rc", "residual")}
                     for s in list(sources) + ["total"]},
        "projected_total": {k: lst(v) for k, v in total.items()},
        "in_band_max": {s: {k: {"projected": lst(proj[s][k][inb].max(axis=0)),
                                "measured": lst(meas[s][k][inb].max(axis=0))}
                            for k in ("rc", "residual")} for s in sources},
        "total_in_band_max": {k: {"projected": lst(total[k][inb].max(axis=0)),
                                  "measured": lst(meas["total"][k][inb].max(axis=0))}
                              for k in ("rc", "residual")},
        "agreement": ag, "agreement_limit_db": limit_db,
        "agreed": all(v["max_db"] is None or v["max_db"] <= limit_db
                      for s in sources for v in ag[s].values()),
        "false_fail_probability": float(min(1.0, n_gauss * p_ff)),
    }
