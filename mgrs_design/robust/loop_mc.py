"""Monte Carlo of one loop over the uncertainty model of ``[uncertainty]`` (arrays, no files).

For every sample (normalized parameters ``delta`` drawn uniformly in ``[-1, 1]^p`` by a seeded
``numpy.random.default_rng``, mapped to physical values by :class:`~.perturbed.Coordinates`) the
closed loop ``N(delta) = F_u(N_aug, Delta)`` of :class:`~.perturbed.ClosedLoopLft` gives

* closed-loop stability (eigenvalues of ``A(delta)``);
* the certified ``||N||inf``: a grid sweep and a bounded golden-section refinement give a value
  actually attained (a lower bound), then ONE Hamiltonian imaginary-axis test at
  ``(1 + rtol)`` times it certifies the upper end of the bracket (Boyd, Balakrishnan and Kabamba
  1989); a crossing raises the lower bound at the crossing frequencies (Bruinsma and Steinbuch
  1990) and the test repeats, at most ``max_tests`` times, then the full
  :func:`mgrs_design.hinf.norm.linf_norm` decides;
* the balanced multivariable disk margin at the plant input and the common delay margin (see
  :func:`~.loop_robustness.sample_metrics`);
* the in-band performance index of :func:`mgrs_design.performance.in_band_index`.

The requirements a sample must meet: stable, ``||N||inf < 1``, disk margin ``alpha >=
[margins] disk_input_alpha`` and delay margin ``>= [margins] delay_margin_samples`` controller
samples.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.optimize as so

from ..hinf.norm import linf_norm
from ..linsys import freqresp_arrays
from ..linsys.hamiltonian import hamiltonian, imaginary_axis_frequencies
from ..performance import in_band_index
from .loop_robustness import LoopModel, _loop_gain, delay_margin, frequency_grid

__all__ = ["Requirements", "LoopMc", "draw_deltas", "certified_hinf", "evaluate_samples",
           "FIELDS", "summarize_loop", "metrics_csv", "default_omega"]

FIELDS = ("stable", "spectral_abscissa", "hinf", "hinf_lower", "peak_rad_s", "disk_alpha",
          "delay_margin_s", "in_band_index", "meets")


@dataclass(frozen=True)
class Requirements:
    """The per-sample requirements (from the mission file's ``[margins]`` table)."""

    hinf_max: float
    disk_alpha_min: float
    delay_margin_min_s: float


@dataclass(frozen=True)
class LoopMc:
    """Everything a worker needs for one loop (picklable): the model, the grids, the
    in-band index data and the requirements."""

    model: LoopModel
    deltas: np.ndarray
    omega: np.ndarray
    band_hz: tuple
    z_rows: tuple
    row_names: tuple
    weight: object
    requirements: Requirements
    rtol: float = 1e-4
    in_band_points_per_decade: int = 50


def draw_deltas(nparam: int, count: int, seed: int) -> np.ndarray:
    """``count`` seeded uniform points of ``[-1, 1]^nparam`` (row k does not depend on count)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(count, nparam))


def _sigma(A, B, C, D, w) -> np.ndarray:
    N = freqresp_arrays(A, B, C, D, 1j * np.atleast_1d(np.asarray(w, dtype=float)))
    return np.linalg.svd(N, compute_uv=False)[..., 0]


def certified_hinf(A, B, C, D, omega, *, rtol: float = 1e-4, max_tests: int = 4
                   ) -> tuple[float, float, float]:
    """``(upper, lower, w_peak)`` with ``lower <= ||N||inf <= upper = (1 + rtol) lower``.

    ``lower`` is a value of ``sigma_max(N(j w_peak))`` (attained); ``upper`` is certified by a
    Hamiltonian test without imaginary-axis eigenvalue. ``N`` must be stable.
    """
    w = np.asarray(omega, dtype=float)
    s = _sigma(A, B, C, D, w)
    i = int(np.argmax(s))
    lower, peak = float(s[i]), float(w[i])
    if 0 < i < w.size - 1 and w[i - 1] > 0:
        res = so.minimize_scalar(lambda x: -float(_sigma(A, B, C, D, [math.exp(x)])[0]),
                                 bounds=(math.log(w[i - 1]), math.log(w[i + 1])),
                                 method="bounded", options={"xatol": 1e-4, "maxiter": 40})
        if -res.fun > lower:
            lower, peak = float(-res.fun), float(math.exp(res.x))
    d0 = float(np.linalg.norm(D, 2)) if D.size else 0.0
    if d0 > lower:
        lower, peak = d0, math.inf
    for _ in range(max_tests):
        gamma = (1.0 + rtol) * lower
        H = hamiltonian(A, B, C, D, gamma)
        if H is not None:
            f = imaginary_axis_frequencies(H)
            if f.size == 0:
                return gamma, lower, peak
            sf = _sigma(A, B, C, D, f)
            j = int(np.argmax(sf))
            if sf[j] <= lower:          # candidates within the tolerance but not above: let
                break                   # the full algorithm decide
            lower, peak = float(sf[j]), float(f[j])
        else:
            break
    g, wp = linf_norm(A, B, C, D, rtol=rtol / 2)
    lower = max(lower, float(g))
    return (1.0 + rtol) * lower, lower, float(wp) if float(g) >= lower else peak


def _one(mc: LoopMc, delta) -> tuple:
    model = mc.model
    A, B, C, D = model.closed.at(delta)
    absc = float(np.max(np.linalg.eigvals(A).real))
    if not absc < 0:
        return (False, absc, math.inf, math.inf, math.nan, 0.0, 0.0, math.nan, False)
    hi, lo, wpk = certified_hinf(A, B, C, D, mc.omega, rtol=mc.rtol)
    L = _loop_gain(model, delta)
    w = mc.omega[mc.omega > 0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dm = float(np.min(ct.disk_margins(L, w)[0]))
    dmg = delay_margin(L, w)
    idx = in_band_index(lambda f: freqresp_arrays(A, B, C, D, 2j * math.pi * f),
                        list(mc.z_rows), list(mc.row_names), mc.band_hz, weight=mc.weight,
                        points_per_decade=mc.in_band_points_per_decade)["in_band_index"]
    r = mc.requirements
    meets = hi < r.hinf_max and dm >= r.disk_alpha_min and dmg >= r.delay_margin_min_s
    return (True, absc, hi, lo, wpk, dm, dmg, float(idx), bool(meets))


def evaluate_samples(mc: LoopMc, a: int, b: int) -> np.ndarray:
    """The metrics of samples ``a .. b - 1`` as a structured array with :data:`FIELDS`."""
    dtype = [(f, bool if f in ("stable", "meets") else float) for f in FIELDS]
    out = np.zeros(b - a, dtype=dtype)
    for k in range(a, b):
        out[k - a] = _one(mc, mc.deltas[k])
    return out


def default_omega(model: LoopModel, points: int = 60) -> np.ndarray:
    """The sweep grid of the samples: :func:`~.loop_robustness.frequency_grid`."""
    return frequency_grid(model, points)


def _finite(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def summarize_loop(mc: LoopMc, metrics: np.ndarray, *, seed: int) -> dict:
    """The JSON-ready summary of one loop's run (``metrics`` from :func:`evaluate_samples`)."""
    S = int(metrics.shape[0])
    h = metrics["hinf"]
    space = mc.model.closed.coords.space
    q = np.quantile(h, [0.5, 0.95, 0.99]) if S else [math.nan] * 3
    # the worst sample: the largest ||N||inf (an unstable sample counts as infinite)
    k = int(np.argmax(np.where(np.isfinite(h), h, np.inf))) if S else 0
    theta = mc.model.closed.coords.physical(mc.deltas[k])
    stable = metrics["stable"]
    r = mc.requirements
    return {
        "samples": S, "seed": int(seed), "rtol": float(mc.rtol),
        "stable": int(np.sum(stable)), "all_stable": bool(np.all(stable)),
        "max_hinf": _finite(np.max(h)) if S else None,
        "quantiles": {"p50": _finite(q[0]), "p95": _finite(q[1]), "p99": _finite(q[2])},
        "above_bound": int(np.sum(~(h < r.hinf_max))), "bound": float(r.hinf_max),
        "requirements_met": float(np.mean(metrics["meets"])) if S else 0.0,
        "requirements": {"hinf_max": r.hinf_max, "disk_alpha_min": r.disk_alpha_min,
                         "delay_margin_min_s": r.delay_margin_min_s},
        "margins": {"min_disk_alpha": _finite(np.min(metrics["disk_alpha"])) if S else None,
                    "min_delay_margin_s": (_finite(np.min(metrics["delay_margin_s"]))
                                           if S else None)},
        "in_band_index": {"max": _finite(np.nanmax(metrics["in_band_index"]))
                          if S and np.any(stable) else None,
                          "p50": _finite(np.nanquantile(metrics["in_band_index"], 0.5))
                          if S and np.any(stable) else None},
        "worst_case": {"index": k, "hinf": _finite(h[k]) if S else None,
                       "stable": bool(stable[k]) if S else None,
                       "peak_frequency_hz": _finite(metrics["peak_rad_s"][k] / (2 * math.pi))
                       if S else None,
                       "margin": _finite(r.hinf_max - h[k]) if S else None,
                       "parameters": {n: float(v) for n, v in zip(space.names, theta)}},
        "max_spectral_abscissa": _finite(np.max(metrics["spectral_abscissa"])) if S else None,
        "ranges": {n: [float(a), float(b)] for n, a, b in zip(space.names, space.lower,
                                                              space.upper)},
    }


def metrics_csv(mc: LoopMc, metrics: np.ndarray) -> str:
    """One row per sample: index, physical parameters, metrics (``repr`` floats, no time)."""
    space = mc.model.closed.coords.space
    head = ["index", *space.names, *FIELDS]
    lines = [",".join(head)]
    for i in range(metrics.shape[0]):
        theta = mc.model.closed.coords.physical(mc.deltas[i])
        row = [str(i), *(repr(float(t)) for t in theta)]
        row += [str(int(metrics[f][i])) if f in ("stable", "meets") else repr(float(metrics[f][i]))
                for f in FIELDS]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"
