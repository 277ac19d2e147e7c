"""Stability margins of a loop ``u = K y`` around a plant ``y = G u`` (pure arrays).

Conventions
-----------
The controller closes the loop as ``u = K y`` (positive feedback as written, N = F_l(P, K),
python-control's lower LFT), so the paper's ``K_df`` is ``-K``. The margins are those of the
negative-feedback loop with the loop transfer

* at the plant input (actuator channels, the controller output ``u``): ``L_i = -K G``,
  sensitivity ``S_i = (I + L_i)^-1 = (I - K G)^-1``, ``T_i = I - S_i``;
* at the plant output (sensor channels, the measurement ``y``): ``L_o = -G K``,
  ``S_o = (I - G K)^-1``, ``T_o = I - S_o``.

``G`` is the control-to-measurement block ``P_22`` of the generalized plant: continuous, the
effective plant ``G F D`` with the Pade delay (the synthesis plant); discrete, the delay-free
plant and thruster lag by zero-order hold, closed with the exported Tustin controller whose
one-sample output delay is part of ``K`` (the loop actually flown, as the artifacts hold it).

Loop-at-a-time margins break one channel with every other loop closed: the SISO loop seen by
channel ``j`` is ``l_j = 1 / S_jj - 1`` (the diagonal entry of the sensitivity at that side).
The gain margins are the factors ``k`` on ``l_j`` nearest to 1 on either side where
``1 + k l_j`` passes through zero on the unit circle (real-axis crossings of the Nyquist
curve, including the Nyquist frequency of a discrete loop): the upper margin ``k > 1`` and the
lower ``k < 1`` (a conditionally stable loop loses stability when its gain *drops*). The phase
margin is ``180 deg - |angle l_j|`` at each unit-gain crossing, the delay margin the phase lag
``angle l_j + 180 deg`` that reaches -1 divided by that crossing frequency (in seconds, also
for a discrete loop). A margin that no crossing limits is ``inf``.

Disk margins (balanced, skew 0, Seiler, Packard, Gahinet 2020, "An introduction to disk
margins", IEEE CSM): the loop tolerates simultaneous independent gain and phase variations
``(1 + delta/2) / (1 - delta/2)`` with ``|delta| < alpha`` in every channel, with
``alpha = 1 / max_w mu(M(jw))`` and ``M = S - I/2`` at one side; for input and output at once
``M = [[S_i - I/2, S_i K], [S_o G, S_o - I/2]]`` (the two loop breaks of the perturbed loop
written as one LFT). ``mu`` is the D-scaled upper bound of SLICOT AB13MD over complex scalar
blocks, exactly what :func:`control.disk_margins` uses. ``alpha`` gives the gain margin
``20 log10((1 + alpha/2) / (1 - alpha/2))`` dB and phase margin ``2 atan(alpha/2)`` deg.

The nominal closed loop must be stable (the designs are certified so before this runs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq, minimize_scalar

__all__ = [
    "LoopResponse", "loop_response", "sensitivity", "loop_at_a_time", "disk_margin_alpha",
    "disk_alpha_curve", "alpha_to_gain_phase", "scaled_norm_upper", "document_margins",
    "margin_metrics", "margin_failures", "margin_summary", "freqresp_hz", "disk_margins", "peak_sensitivities",
    "loop_margins", "margin_grid_hz",
]

_EPS = float(np.finfo(float).eps)


def _abcd(sys):
    if isinstance(sys, (tuple, list)):
        return tuple(np.atleast_2d(np.asarray(m, dtype=float)) for m in sys[:4])
    if isinstance(sys, dict):
        return tuple(np.atleast_2d(np.asarray(sys[k], dtype=float)) for k in "ABCD")
    return tuple(np.atleast_2d(np.asarray(getattr(sys, k), dtype=float)) for k in "ABCD")


class _Response:
    """``C (x I - A)^-1 B + D`` at complex points ``x``: balanced Hessenberg form once, then a
    batched LU solve per point (backward stable at each point)."""

    def __init__(self, sys):
        A, B, C, D = _abcd(sys)
        self.D = D
        self.n = A.shape[0] if A.size else 0
        if self.n:
            Ab, (sc, _) = sla.matrix_balance(A, permute=False, separate=True)
            H, Q = sla.hessenberg(Ab, calc_q=True)
            self.H, self.B, self.C = H, Q.T @ (B / sc[:, None]), (C * sc[None, :]) @ Q

    def __call__(self, x) -> np.ndarray:
        x = np.atleast_1d(np.asarray(x, dtype=complex))
        out = np.broadcast_to(self.D, (x.size,) + self.D.shape).astype(complex)
        if not self.n:
            return out
        M = x[:, None, None] * np.eye(self.n)[None] - self.H[None]
        X = np.linalg.solve(M, np.broadcast_to(self.B, (x.size,) + self.B.shape))
        return out + self.C[None] @ X


@dataclass(frozen=True)
class LoopResponse:
    """Frequency responses of a plant and a controller, evaluated together.

    Attributes
    ----------
    dt : float or None
        Sample time (s) of a discrete loop, ``None`` for a continuous one.
    nyquist_hz : float or None
    """

    G: Callable
    K: Callable
    dt: float | None
    nyquist_hz: float | None

    def point(self, f_hz) -> np.ndarray:
        w = 2.0 * math.pi * np.atleast_1d(np.asarray(f_hz, dtype=float))
        return np.exp(1j * w * self.dt) if self.dt else 1j * w

    def __call__(self, f_hz):
        """``(G(jw), K(jw))``, shapes ``(F, p, m)`` and ``(F, m, p)``."""
        x = self.point(f_hz)
        return self.G(x), self.K(x)


def loop_response(G, K, dt: float | None = None) -> LoopResponse:
    """Evaluators of ``G`` (``u -> y``) and ``K`` (``y -> u``, ``u = K y``).

    Parameters
    ----------
    G, K : StateSpace or (A, B, C, D)
    dt : float, optional
        Sample time of a discrete loop (both systems discrete at ``dt``).
    """
    dt = None if dt is None else float(dt)
    return LoopResponse(_Response(G), _Response(K), dt, None if dt is None else 0.5 / dt)


def sensitivity(Gjw: np.ndarray, Kjw: np.ndarray) -> dict[str, np.ndarray]:
    """``S_i = (I - K G)^-1``, ``T_i = I - S_i``, ``S_o = (I - G K)^-1``, ``T_o = I - S_o``."""
    m, p = Kjw.shape[-2], Gjw.shape[-2]
    Si = np.linalg.inv(np.eye(m) - Kjw @ Gjw)
    So = np.linalg.inv(np.eye(p) - Gjw @ Kjw)
    return {"S_i": Si, "T_i": np.eye(m) - Si, "S_o": So, "T_o": np.eye(p) - So}


def margin_grid_hz(G, K, dt: float | None = None, *, points_per_decade: int = 100,
                   margin_decades: float = 1.0) -> np.ndarray:
    """Logarithmic grid (Hz) spanning the pole magnitudes of ``G`` and ``K`` with
    ``margin_decades`` either side (up to the Nyquist frequency, included, when discrete)."""
    mags = []
    for sys in (G, K):
        A = _abcd(sys)[0]
        if A.size:
            lam = np.linalg.eigvals(A)
            if dt:   # z = exp(s dt); poles at z = 0 (the delay register) have no s
                lam = lam[np.abs(lam) > 0]
                lam = np.log(lam.astype(complex)) / dt
            mag = np.abs(lam)
            if mag.size:
                mags.extend(mag[mag > _EPS * max(float(np.max(mag)), 1.0)])
    if not mags:   # static loop: one decade either side of 1 rad/s (or of the Nyquist frequency)
        mags = [math.pi / dt if dt else 1.0]
    lo = math.log10(min(mags) / (2.0 * math.pi)) - margin_decades
    hi = math.log10(max(mags) / (2.0 * math.pi)) + margin_decades
    if dt:
        hi = min(hi, math.log10(0.5 / dt))
    n = max(int(math.ceil((hi - lo) * points_per_decade)) + 1, 2)
    f = np.logspace(lo, hi, n)
    if dt:
        f[-1] = 0.5 / dt
    return f


def _diag_loop(resp: LoopResponse, side: str, j: int) -> Callable[[np.ndarray], np.ndarray]:
    key = "S_i" if side == "input" else "S_o"

    def lj(f):
        S = sensitivity(*resp(f))[key]
        return 1.0 / S[:, j, j] - 1.0
    return lj


def _roots(fun, f: np.ndarray, vals: np.ndarray, rtol: float, max_iter: int) -> list[float]:
    """Sign changes of real ``vals`` on the grid, refined by Brent's method in log f."""
    out = []
    s = np.sign(vals)
    for i in np.nonzero(s[:-1] * s[1:] < 0)[0]:
        a, b = math.log(f[i]), math.log(f[i + 1])
        x = brentq(lambda t: float(fun(math.exp(t))), a, b, xtol=rtol, rtol=4 * _EPS,
                   maxiter=max_iter)
        out.append(math.exp(x))
    return out


def loop_at_a_time(resp: LoopResponse, f_hz: np.ndarray, side: str, j: int, *,
                   rtol: float = 1e-12, max_iter: int = 200) -> dict:
    """Gain, phase and delay margins of channel ``j`` broken at ``side``, the others closed.

    Parameters
    ----------
    resp : LoopResponse
    f_hz : ndarray
        Search grid (Hz, increasing); crossings between grid points are refined.
    side : {"input", "output"}
    j : int
    rtol : float
        Tolerance of the crossing refinement, in ``log f`` (relative frequency).
    max_iter : int
        Bound on the refinement iterations per crossing.

    Returns
    -------
    dict
        ``gain_margin_upper``, ``gain_margin_lower`` (factors, ``inf`` / ``0`` when none),
        ``gain_margin_db`` (the smaller in dB of the two), ``gain_crossings_hz``,
        ``phase_margin_deg``, ``delay_margin_s``, ``phase_crossover_hz``, ``gain_crossover_hz``.
    """
    lj = _diag_loop(resp, side, j)
    L = lj(f_hz)
    # real-axis crossings on the negative side: candidates for the critical gain 1/|L|
    xs = [f for f in _roots(lambda f: lj(f).imag[0], f_hz, L.imag, rtol, max_iter)]
    reals = [(float(lj(f)[0].real), f) for f in xs]
    if resp.dt:   # the Nyquist point z = -1 is on the real axis
        reals.append((float(lj(resp.nyquist_hz)[0].real), resp.nyquist_hz))
    up, lo, f_up, f_lo = math.inf, 0.0, None, None
    for x, f in reals:
        if x < 0:
            k = -1.0 / x
            if k > 1 and k < up:
                up, f_up = k, f
            elif k < 1 and k > lo:
                lo, f_lo = k, f
    gm_up = 20.0 * math.log10(up) if math.isfinite(up) else math.inf
    gm_lo = -20.0 * math.log10(lo) if lo > 0 else math.inf
    gm_db = min(gm_up, gm_lo)
    # unit-gain crossings: phase and delay margins
    pm, dm, f_pm = math.inf, math.inf, None
    for f in _roots(lambda f: abs(lj(f)[0]) - 1.0, f_hz, np.abs(L) - 1.0, rtol, max_iter):
        phi = float(np.angle(lj(f)[0]))
        p = math.pi - abs(phi)
        if p < pm:
            pm, f_pm = p, f
        dm = min(dm, (phi + math.pi) / (2.0 * math.pi * f))
    return {"gain_margin_upper": up, "gain_margin_lower": lo, "gain_margin_db": gm_db,
            "phase_crossover_hz": f_up if gm_up <= gm_lo else f_lo,
            "phase_margin_deg": math.degrees(pm), "delay_margin_s": dm,
            "gain_crossover_hz": f_pm}


def scaled_norm_upper(Ms: np.ndarray, *, max_iter: int = 150, rtol: float = 1e-7) -> np.ndarray:
    """``min over diagonal D > 0 of ||D M D^-1||_2`` for a stack of square matrices.

    Every diagonal ``D`` commutes with a perturbation of independent complex scalars, so each
    iterate is an *upper bound* of ``mu`` (its minimum the classical D-scaled bound that AB13MD
    also computes; convex in ``log D``). Vectorized over the stack: start from the balancing of
    ``|M|`` (power-of-two scaling, which removes the SI units' spread between the blocks), then
    gradient steps on ``log D`` (gradient ``sigma (|u_k|^2 - |v_k|^2)`` from the top singular
    vectors) with a per-matrix step that grows on success and halves on failure. Stops after
    ``max_iter`` steps or when every step is below ``rtol``; returns the best bound seen.
    """
    Ms = np.asarray(Ms, dtype=complex)
    F, n = Ms.shape[0], Ms.shape[1]
    x = np.zeros((F, n))
    for i in range(F):
        _, (sc, _) = sla.matrix_balance(np.abs(Ms[i]), permute=False, separate=True)
        x[i] = -np.log(sc)

    def evaluate(x, idx):
        e = np.exp(x)
        U, sv, Vh = np.linalg.svd(Ms[idx] * e[:, :, None] / e[:, None, :])
        u, v = U[:, :, 0], Vh[:, 0, :].conj()
        return sv[:, 0], sv[:, :1] * (np.abs(u) ** 2 - np.abs(v) ** 2)

    best, g = evaluate(x, np.arange(F))
    step = np.full(F, 0.1)
    for _ in range(max_iter):
        gn = np.linalg.norm(g, axis=1)
        idx = np.nonzero((gn > 0) & (step > rtol))[0]
        if idx.size == 0:
            break
        xn = x[idx] - (step[idx] / gn[idx])[:, None] * g[idx]
        val, gnew = evaluate(xn, idx)
        ok = val < best[idx]
        good, bad = idx[ok], idx[~ok]
        x[good], best[good], g[good] = xn[ok], val[ok], gnew[ok]
        step[good] *= 1.5
        step[bad] *= 0.5
    return best


def disk_margin_alpha(M: np.ndarray, *, method: str = "ab13md") -> float:
    """``1 / mu(M)`` over independent complex scalar perturbations (``mu`` upper bound).

    ``method = "ab13md"``: SLICOT's D-scaled bound, as :func:`control.disk_margins`;
    ``"dscale"``: :func:`scaled_norm_upper` (the same kind of bound by direct minimization,
    used where AB13MD's iteration is slow: the input-and-output matrix, whose off-diagonal
    blocks carry the SI units; never optimistic). For a 1 x 1 ``M`` this is ``1 / |M|``.
    """
    M = np.asarray(M, dtype=complex)
    n = M.shape[0]
    if n == 1:
        mu = abs(M[0, 0])
    elif method == "ab13md":
        from slycot import ab13md
        mu = ab13md(np.asfortranarray(M), np.ones(n, dtype=int), 2 * np.ones(n, dtype=int))[0]
    else:
        mu = float(scaled_norm_upper(M[None])[0])
    return math.inf if mu == 0 else 1.0 / float(mu)


def _disk_matrix(resp: LoopResponse, f, which: str) -> np.ndarray:
    Gjw, Kjw = resp(f)
    s = sensitivity(Gjw, Kjw)
    m, p = Kjw.shape[-2], Gjw.shape[-2]
    if which == "input":
        return s["S_i"] - 0.5 * np.eye(m)
    if which == "output":
        return s["S_o"] - 0.5 * np.eye(p)
    if which == "both":
        top = np.concatenate([s["S_i"] - 0.5 * np.eye(m), s["S_i"] @ Kjw], axis=-1)
        bot = np.concatenate([s["S_o"] @ Gjw, s["S_o"] - 0.5 * np.eye(p)], axis=-1)
        return np.concatenate([top, bot], axis=-2)
    raise ValueError(f"which: expected 'input', 'output' or 'both', found {which!r}")


def disk_alpha_curve(resp: LoopResponse, f_hz, which: str) -> np.ndarray:
    """The balanced disk margin ``alpha(f)`` at each frequency (``which``: input, output,
    both)."""
    f_hz = np.atleast_1d(np.asarray(f_hz, dtype=float))
    Ms = _disk_matrix(resp, f_hz, which)
    if which == "both":
        mu = scaled_norm_upper(Ms)
        return np.where(mu > 0, 1.0 / np.where(mu > 0, mu, 1.0), np.inf)
    return np.array([disk_margin_alpha(M) for M in Ms])


def alpha_to_gain_phase(alpha: float) -> tuple[float, float]:
    """Skew-0 disk: gain margin ``20 log10((1 + a/2) / (1 - a/2))`` dB (``inf`` for
    ``alpha >= 2``) and phase margin ``2 atan(alpha / 2)`` deg (90 deg for ``alpha >= 2``)."""
    if alpha >= 2.0:
        return math.inf, 90.0
    a = 0.5 * alpha
    return 20.0 * math.log10((1.0 + a) / (1.0 - a)), math.degrees(2.0 * math.atan(a))


def _refine_min(fun, f: np.ndarray, vals: np.ndarray, rtol: float, max_iter: int):
    i = int(np.argmin(vals))
    lo, hi = math.log(f[max(i - 1, 0)]), math.log(f[min(i + 1, f.size - 1)])
    best = (float(vals[i]), float(f[i]))
    if hi > lo:
        r = minimize_scalar(lambda t: fun(math.exp(t)), bounds=(lo, hi), method="bounded",
                            options={"xatol": rtol, "maxiter": max_iter})
        if r.fun < best[0]:
            best = (float(r.fun), float(math.exp(r.x)))
    return best


def disk_margins(resp: LoopResponse, f_hz: np.ndarray, which: str, *, rtol: float = 1e-9,
                 max_iter: int = 200, coarse: int = 2) -> dict:
    """Smallest balanced disk margin over frequency, refined around the grid minimum.

    ``coarse``: the input-and-output margin is searched on every ``coarse``-th grid point.

    Returns
    -------
    dict
        ``alpha``, ``gain_margin_db``, ``phase_margin_deg``, ``frequency_hz``.
    """
    if which == "both" and coarse > 1:   # the slow one: a coarser search grid, then refined
        f_hz = np.union1d(f_hz[::coarse], f_hz[-1:])
    a = disk_alpha_curve(resp, f_hz, which)
    alpha, f = _refine_min(lambda x: float(disk_alpha_curve(resp, x, which)[0]), f_hz, a,
                           rtol, max_iter)
    gm, pm = alpha_to_gain_phase(alpha)
    return {"alpha": alpha, "gain_margin_db": gm, "phase_margin_deg": pm, "frequency_hz": f}


def peak_sensitivities(resp: LoopResponse, f_hz: np.ndarray, *, rtol: float = 1e-9,
                       max_iter: int = 200) -> dict:
    """Peak largest singular value of ``S_i``, ``T_i``, ``S_o``, ``T_o`` and its frequency."""
    out = {}
    for key in ("S_i", "T_i", "S_o", "T_o"):
        def neg(f, key=key):
            return -float(np.linalg.norm(sensitivity(*resp(f))[key][0], 2))
        vals = -np.linalg.norm(sensitivity(*resp(f_hz))[key], 2, axis=(1, 2))
        v, f = _refine_min(neg, f_hz, vals, rtol, max_iter)
        out[f"peak_{key}"] = -v
        out[f"peak_{key}_hz"] = f
    return out


def loop_margins(G, K, dt: float | None = None, *, inputs: Sequence[str],
                 outputs: Sequence[str], f_hz=None, points_per_decade: int = 100,
                 rtol: float = 1e-9) -> dict:
    """Every margin of the loop ``u = K y``, ``y = G u``.

    Parameters
    ----------
    G : StateSpace or (A, B, C, D)
        ``u -> y`` (``P_22``).
    K : StateSpace or (A, B, C, D)
        ``y -> u``.
    dt : float, optional
        Sample time of a discrete loop.
    inputs, outputs : sequence of str
        Names of the actuator channels (``u``) and the sensor channels (``y``).
    f_hz : array_like, optional
        Search grid; default :func:`margin_grid_hz`.
    points_per_decade : int
    rtol : float
        Relative (log-frequency) tolerance of the refinements.

    Returns
    -------
    dict
        ``disk_input``, ``disk_output``, ``disk_both`` (see :func:`disk_margins`),
        ``loop_at_a_time`` (list of ``side``, ``channel``, ``gain_margin_db``,
        ``gain_margin_upper_db``, ``gain_margin_lower_db``, ``phase_margin_deg``,
        ``delay_margin_s``), ``peak_S_i``, ``peak_T_i``, ``peak_S_o``, ``peak_T_o`` (and
        ``..._hz``). Infinite margins are ``inf``.
    """
    resp = loop_response(G, K, dt)
    f = (margin_grid_hz(G, K, dt, points_per_decade=points_per_decade) if f_hz is None
         else np.asarray(f_hz, dtype=float))
    out: dict = {w: disk_margins(resp, f, w, rtol=rtol)
                 for w in ("input", "output", "both")}
    out = {f"disk_{k}": v for k, v in out.items()}
    lat = []
    for side, names in (("input", inputs), ("output", outputs)):
        for j, name in enumerate(names):
            r = loop_at_a_time(resp, f, side, j)
            up, lo = r["gain_margin_upper"], r["gain_margin_lower"]
            lat.append({
                "side": side, "channel": str(name), "gain_margin_db": r["gain_margin_db"],
                "gain_margin_upper_db": 20 * math.log10(up) if math.isfinite(up) else math.inf,
                "gain_margin_lower_db": -20 * math.log10(lo) if lo > 0 else math.inf,
                "phase_margin_deg": r["phase_margin_deg"], "delay_margin_s": r["delay_margin_s"],
            })
    out["loop_at_a_time"] = lat
    out.update(peak_sensitivities(resp, f, rtol=rtol))
    return out


def _p22(gp: dict) -> tuple[np.ndarray, ...]:
    nw, nz = int(gp["n_exogenous"]), int(gp["n_performance"])
    A, B, C, D = (np.asarray(gp[k], dtype=float) for k in "ABCD")
    return A, B[:, nw:], C[nz:, :], D[nz:, nw:]


def document_margins(doc: dict, **kw) -> dict:
    """Margins of a controller document (``mgrs-design/controller/v1`` dict).

    ``continuous``: ``P_22`` of ``generalized_plant`` (with the Pade delay) and
    ``controller.continuous``; ``discrete``: ``P_22`` of ``generalized_plant_discrete`` (plant
    and lag by zero-order hold) and ``controller.discrete`` (Tustin, with the one-sample delay).
    Channel names are the controller's output (actuator) and input (sensor) names without
    units. ``**kw`` goes to :func:`loop_margins`.
    """
    gp, gpd = doc["generalized_plant"], doc["generalized_plant_discrete"]
    part = {k: gp[k] for k in ("n_exogenous", "n_performance")}
    ctrl = doc["controller"]
    ins = [s.split(" [")[0] for s in ctrl["outputs"]]
    outs = [s.split(" [")[0] for s in ctrl["inputs"]]
    Kc = tuple(np.asarray(ctrl["continuous"][k], dtype=float) for k in "ABCD")
    Kd = tuple(np.asarray(ctrl["discrete"][k], dtype=float) for k in "ABCD")
    return {"continuous": loop_margins(_p22(gp), Kc, None, inputs=ins, outputs=outs, **kw),
            "discrete": loop_margins(_p22({**gpd, **part}), Kd, float(gpd["dt"]),
                                     inputs=ins, outputs=outs, **kw)}


def _finite(x):
    """JSON-ready: ``inf`` (no crossing limits the margin) becomes ``None``."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def margin_metrics(doc: dict, **kw) -> dict:
    """``metrics.margins`` of a controller document: ``continuous`` and ``discrete``, each with
    ``disk_input``, ``disk_output``, ``disk_both`` (``alpha``, ``gain_margin_db``,
    ``phase_margin_deg``, ``frequency_hz``), ``loop_at_a_time`` (``side``, ``channel``,
    ``gain_margin_db`` the smaller of the upper and lower margins, ``gain_margin_upper_db``,
    ``gain_margin_lower_db``, ``phase_margin_deg``, ``delay_margin_s``) and the sensitivity
    peaks ``peak_S_i``, ``peak_T_i``, ``peak_S_o``, ``peak_T_o`` (with ``..._hz``); plus
    ``sample_time_s`` (the controller's). An unlimited margin is ``None``."""
    raw = document_margins(doc, **kw)
    out: dict = {}
    for kind, r in raw.items():
        o = {k: {a: _finite(b) for a, b in r[k].items()}
             for k in ("disk_input", "disk_output", "disk_both")}
        o["loop_at_a_time"] = [{a: (b if a in ("side", "channel") else _finite(b))
                                for a, b in item.items()} for item in r["loop_at_a_time"]]
        o.update({k: _finite(v) for k, v in r.items() if k.startswith("peak_")})
        out[kind] = o
    out["sample_time_s"] = float(doc["controller"]["discrete"]["dt"])
    return out


def margin_failures(metrics: dict, requirements, loop: str) -> list[str]:
    """One line per margin below its requirement, continuous and discrete.

    Parameters
    ----------
    metrics : dict
        A design's ``metrics`` (with ``margins`` from :func:`margin_metrics`).
    requirements : MarginRequirements
        ``gain_margin_db``, ``phase_margin_deg``, ``delay_margin_samples``,
        ``disk_input_alpha`` (the mission's ``[margins]``).
    loop : str
        Named in each line.

    Returns
    -------
    list of str
        Empty when every margin is met; a design without ``metrics.margins`` fails with one
        line saying so. ``None`` (unlimited) meets every requirement.
    """
    m = metrics.get("margins")
    if not isinstance(m, dict):
        return [f"{loop}: metrics.margins missing (run make designs)"]
    dt = float(m["sample_time_s"])
    delay_req = requirements.delay_margin_samples * dt
    lines = []

    def below(value, req):
        return value is not None and not float(value) >= req

    for kind in ("continuous", "discrete"):
        r = m[kind]
        alpha = r["disk_input"]["alpha"]
        if below(alpha, requirements.disk_input_alpha):
            lines.append(f"{loop} ({kind}): input disk margin alpha = {alpha:.4g} "
                         f"(+-{r['disk_input']['gain_margin_db']:.3g} dB, "
                         f"+-{r['disk_input']['phase_margin_deg']:.3g} deg) below the "
                         f"required {requirements.disk_input_alpha:g}")
        for item in r["loop_at_a_time"]:
            where = f"{loop} ({kind}): {item['side']} {item['channel']}"
            for key, req, unit in (("gain_margin_db", requirements.gain_margin_db, "dB"),
                                   ("phase_margin_deg", requirements.phase_margin_deg, "deg"),
                                   ("delay_margin_s", delay_req, "s")):
                if below(item[key], req):
                    what = key.replace("_db", "").replace("_deg", "").replace("_s", "")
                    extra = (f" ({requirements.delay_margin_samples:g} samples of {dt:g} s)"
                             if key == "delay_margin_s" else "")
                    lines.append(f"{where}: {what.replace('_', ' ')} = {item[key]:.4g} {unit} "
                                 f"below the required {req:.4g} {unit}{extra}")
    return lines


def freqresp_hz(sys) -> Callable[[np.ndarray], np.ndarray]:
    """``f_hz -> C (j 2 pi f I - A)^-1 B + D``, shape ``(F, p, m)`` (continuous ``sys``)."""
    r = _Response(sys)
    return lambda f: r(2j * math.pi * np.atleast_1d(np.asarray(f, dtype=float)))


def margin_summary(margins: dict) -> dict:
    """Worst figures over both loops (continuous, discrete) for one-line summaries:
    ``margin_gain_db``, ``margin_phase_deg``, ``margin_delay_s``, ``margin_disk_input_alpha``
    (``None`` when unlimited everywhere)."""
    def worst(values):
        v = [x for x in values if x is not None]
        return min(v) if v else None
    kinds = [margins[k] for k in ("continuous", "discrete")]
    lat = [i for r in kinds for i in r["loop_at_a_time"]]
    return {"margin_gain_db": worst(i["gain_margin_db"] for i in lat),
            "margin_phase_deg": worst(i["phase_margin_deg"] for i in lat),
            "margin_delay_s": worst(i["delay_margin_s"] for i in lat),
            "margin_disk_input_alpha": worst(r["disk_input"]["alpha"] for r in kinds)}
