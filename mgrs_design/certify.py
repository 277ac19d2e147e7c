"""Certification of an exported design: the discrete loop gate.

The plant discretized by zero-order hold, closed with the exported discrete controller
(delay register included), must be stable; its discrete ``||N_d||inf`` is computed by the
Hamiltonian solver and cross-checked by a frequency sweep, and stored in the artifact's
``metrics``.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .linsys import (PartitionedPlant, as_arrays, balance_states, is_stable, lft, scale_states, sigma_max,
                     spectral_abscissa)

__all__ = ["verify_discrete_loop", "discrete_hinfnorm", "sweep_peak"]

_EPS = float(np.finfo(float).eps)


def sweep_peak(A, B, C, D, dt=None, *, points=600, zoom_levels=4):
    """A lower bound of ||G||inf from a frequency sweep, refined around its maximum.

    The grid is log-spaced from a decade below the slowest pole (or zero) frequency to the
    Nyquist frequency ``pi/dt`` (discrete) or a decade above the fastest pole (continuous), plus
    0, the Nyquist frequency and every pole's frequency; then ``zoom_levels`` bounded rounds of
    ``points // 10`` points zoom in on the best point. Used as an independent cross-check of the
    norm solver (a missed narrow peak near 0 Hz makes the solver answer low).

    Parameters
    ----------
    A, B, C, D : array_like
        Stable realization.
    dt : float, optional
        Sample time (None: continuous).
    points : int
        Size of the first grid.
    zoom_levels : int
        Refinement rounds.

    Returns
    -------
    (float, float)
        ``(peak gain, frequency [rad/s])``.
    """
    A, B, C, D = as_arrays((A, B, C, D), name="system")
    if A.shape[0] == 0:
        return float(np.linalg.norm(D, 2)) if D.size else 0.0, 0.0
    eig = np.linalg.eigvals(A)
    if dt is None:
        wp = np.abs(eig)
    else:
        wp = np.abs(np.log(eig.astype(complex))) / dt  # |s| of the pole, z = e^{s dt}
    wp = wp[wp > 0]
    w_hi = np.pi / dt if dt is not None else 10.0 * (wp.max() if wp.size else 1.0)
    w_lo = 0.1 * wp.min() if wp.size else 1e-6 * w_hi
    w_lo = min(max(w_lo, w_hi * _EPS), w_hi)
    imag = np.abs(np.log(eig.astype(complex)).imag) / dt if dt is not None else np.abs(eig.imag)
    grid = np.unique(np.concatenate([[0.0, w_hi], np.geomspace(w_lo, w_hi, points),
                                     imag[(imag > 0) & (imag <= w_hi)]]))

    def gains(w):
        pts = np.exp(1j * w * dt) if dt is not None else 1j * w
        return sigma_max(A, B, C, D, points=pts, transform="none")

    g = gains(grid)
    i = int(np.argmax(g))
    best_g, best_w = float(g[i]), float(grid[i])
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    for _ in range(int(zoom_levels)):
        w = np.linspace(lo, hi, max(points // 10, 5))
        g = gains(w)
        j = int(np.argmax(g))
        if g[j] > best_g:
            best_g, best_w = float(g[j]), float(w[j])
        lo, hi = w[max(j - 1, 0)], w[min(j + 1, len(w) - 1)]
    return best_g, best_w


def discrete_hinfnorm(A, B, C, D, dt):
    """``(||G||inf, peak [rad/s], solver name)`` of a stable discrete system.

    Computed by :func:`mgrs_design.hinf.hinfnorm` after a diagonal similarity scaling of the
    state by powers of two (:func:`mgrs_design.linsys.balance_states`; exact, the transfer function is
    unchanged), so that states in very different physical units do not make the solver's
    conditioning tests fail.
    """
    import control

    from .hinf import hinfnorm

    A, B, C, D = as_arrays((A, B, C, D), name="system")
    if A.shape[0]:
        A, B, C = scale_states(balance_states(A), A, B, C)
    norm, peak = hinfnorm(control.ss(A, B, C, D, dt))
    return float(norm), float(peak), "mgrs_design.hinf.hinfnorm"


def _blocks(design) -> tuple[PartitionedPlant, tuple, float]:
    """(P_d, K_d, dt) from a :class:`~mgrs_design.artifact.Design` or a document."""
    if isinstance(design, Mapping):
        gp, pd = design["generalized_plant"], design["generalized_plant_discrete"]
        kd = design["controller"]["discrete"]
        P = tuple(np.asarray(pd[k], dtype=float) for k in "ABCD")
        K = tuple(np.asarray(kd[k], dtype=float) for k in "ABCD")
        nu, ny, dt = int(gp["n_control"]), int(gp["n_measurement"]), float(kd["dt"])
    else:
        Pd, Kd = design.P_discrete, design.K_discrete
        P, K = (Pd.A, Pd.B, Pd.C, Pd.D), (Kd.A, Kd.B, Kd.C, Kd.D)
        nu, ny, dt = design.n_control, design.n_measurement, float(design.dt)
    return PartitionedPlant.from_arrays(P, n_control=nu, n_measurement=ny, dt=dt), K, dt


def verify_discrete_loop(design: Any, *, margin=0.0, sweep_rtol=1e-6) -> dict:
    """Close the discrete generalized plant with the exported controller; stability, ||N_d||inf.

    ``generalized_plant_discrete`` holds the physical plant (thruster lag and dynamics)
    discretized by zero-order hold, exact for held commands, and the weights by Tustin
    (``method = "zoh-plant+tustin-weights"``).

    This is the export gate: the plant discretized by zero-order hold, closed with the discrete
    controller, must be stable, and its discrete ``||N||inf`` is reported in ``metrics``. The
    delay is the ``delay_samples`` register inside ``controller.discrete``; the Pade delay of
    the continuous design is absent from ``generalized_plant_discrete``.

    Parameters
    ----------
    design : Design or Mapping
        A design read by :func:`mgrs_design.artifact.read_design`, or the document dict before
        it is written.
    margin : float
        Stability margin passed to :func:`is_stable`.
    sweep_rtol : float
        The norm is cross-checked by :func:`sweep_peak` (a lower bound); when the sweep exceeds
        the solver's value by more than this relative amount the solver missed a peak and the
        sweep value is reported instead (``norm_solver`` says so).

    Returns
    -------
    dict
        ``discrete_stable`` (bool), ``discrete_gamma`` (float, None when unstable),
        ``discrete_peak_frequency_hz`` (float or None), ``discrete_spectral_radius``,
        ``discrete_gamma_sweep`` (the sweep's lower bound) and ``norm_solver``.
    """
    P, K, dt = _blocks(design)
    A, B, C, D = lft(P, K)
    rho = spectral_abscissa(A, dt)
    stable = is_stable(A, dt, margin=margin)
    gamma = peak_hz = sweep = None
    solver = None
    if stable:
        gamma, peak, solver = discrete_hinfnorm(A, B, C, D, dt)
        sweep, w_sweep = sweep_peak(A, B, C, D, dt)
        if not np.isfinite(gamma):
            # a stable loop has a finite norm: the solver's boundary test misfired
            gamma, peak, solver = sweep, w_sweep, f"frequency sweep ({solver} returned inf)"
        elif sweep > gamma * (1.0 + sweep_rtol):
            # the solver missed a peak the sweep found: report the larger, say so
            gamma, peak, solver = sweep, w_sweep, f"{solver} (raised to the frequency sweep)"
        peak_hz = peak / (2.0 * np.pi)
    return {"discrete_gamma": gamma, "discrete_stable": stable,
            "discrete_peak_frequency_hz": peak_hz, "discrete_spectral_radius": rho,
            "discrete_gamma_sweep": sweep, "norm_solver": solver}
