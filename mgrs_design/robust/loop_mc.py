"""Monte Carlo of one loop over the uncertainty model of ``[uncertainty]`` (arrays, no files).

For every sample (normalized parameters ``delta`` drawn uniformly in ``[-1, 1]^p`` by a seeded
``numpy.random.default_rng``, mapped to physical values by :class:`~.perturbed.Coordinates`) the
closed loop ``N(delta) = F_u(N_aug, Delta)`` of :class:`~.perturbed.ClosedLoopLft` gives

* closed-loop stability (eigenvalues of ``A(delta)``);
* the certified ``||N||inf`` (:func:`certified_hinf`): the sample's own response on the sweep
  grid of the shared :class:`~.sample_engine.Engine` (one Hessenberg reduction of ``A(delta)``,
  then compiled Hessenberg solves) locates the peak, a bounded refinement in ``log w`` by direct
  solves (:func:`~.sample_engine.refine_peak`) gives a value actually attained (the lower
  bound), then ONE Hamiltonian
  imaginary-axis test at ``(1 + rtol)`` times it certifies the upper end of the bracket (Boyd,
  Balakrishnan and Kabamba 1989) with the Bruinsma and Steinbuch (1990) sign check of its
  candidate crossings; a check point above the level raises the lower bound and the test
  repeats (at most three), then the full :func:`mgrs_design.hinf.norm.linf_norm` decides;
* the balanced multivariable disk margin at the plant input and the common delay margin, from
  the loop gain ``L(j w) = -K(j w) G(j w)`` on the positive part of the grid
  (:func:`~.sample_engine.disk_margin_input`,
  :func:`~.loop_robustness.delay_margin_response`);
* the in-band performance index of :func:`mgrs_design.analysis.inband.in_band_index` (its rows of
  ``N(delta)`` from the same Hessenberg form).

The requirements a sample must meet (:class:`Requirements`): stable, ``||N||inf < 1``, and
(the mission model) disk margin ``alpha >= [margins] disk_input_alpha`` and delay margin ``>=
[margins] delay_margin_samples`` controller samples; the paper's Sec. 6.2 claim asks only the
first two. One sample's metrics are a :class:`SampleMetrics`; a run's, a structured array with
the fields :data:`FIELDS`.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass, fields

import numpy as np

from mgrs_design.hinf.norm import linf_norm
from mgrs_design.linsys import HessenbergResponse, finite_or_none, freqresp_arrays, upper_lft
from mgrs_design.analysis.inband import in_band_index
from mgrs_design.robust.loop_robustness import LoopModel, delay_margin_response, frequency_grid
from mgrs_design.robust.sample_engine import (build_engine, certify_level, disk_margin_input,
                                              refine_peak)

__all__ = ["Requirements", "LoopMc", "SampleMetrics", "draw_deltas", "certified_hinf",
           "sample_metrics", "evaluate_samples", "engine_for", "worst_case_search",
           "FIELDS", "summarize_loop", "metrics_csv", "default_omega"]


@dataclass(frozen=True)
class Requirements:
    """The per-sample requirements (the mission file's ``[margins]`` table).

    ``None`` for a margin the model does not require (the paper's claim: stability and
    ``||N||inf < hinf_max`` only); the margin is still computed and reported.
    """

    hinf_max: float
    disk_alpha_min: float | None
    delay_margin_min_s: float | None

    def met(self, hinf: float, disk_alpha: float, delay_margin_s: float) -> bool:
        """Whether a stable sample with these metrics meets every requirement."""
        return bool(hinf < self.hinf_max
                    and (self.disk_alpha_min is None or disk_alpha >= self.disk_alpha_min)
                    and (self.delay_margin_min_s is None
                         or delay_margin_s >= self.delay_margin_min_s))


@dataclass(frozen=True)
class SampleMetrics:
    """The metrics of one sample (one row of ``samples.csv``).

    Attributes
    ----------
    stable : bool
        Every eigenvalue of ``A(delta)`` in the open left half-plane.
    spectral_abscissa : float
        Their largest real part (rad/s).
    hinf, hinf_lower : float
        The certified bracket ``hinf_lower <= ||N||inf <= hinf`` (``inf`` when unstable).
    peak_rad_s : float
        Where ``hinf_lower`` is attained (``inf``: the high-frequency limit).
    disk_alpha : float
        Balanced multivariable disk margin at the plant input (0 when unstable).
    delay_margin_s : float
        Common extra delay in every control channel (0 when unstable).
    in_band_index : float
        :func:`mgrs_design.analysis.inband.in_band_index` (NaN when unstable).
    meets : bool
        Every requirement of :class:`Requirements` met.
    """

    stable: bool
    spectral_abscissa: float
    hinf: float
    hinf_lower: float
    peak_rad_s: float
    disk_alpha: float
    delay_margin_s: float
    in_band_index: float
    meets: bool

    @classmethod
    def unstable(cls, spectral_abscissa: float) -> "SampleMetrics":
        return cls(False, spectral_abscissa, math.inf, math.inf, math.nan, 0.0, 0.0, math.nan,
                   False)


FIELDS = tuple(f.name for f in fields(SampleMetrics))
"""The columns of the metrics (the fields of :class:`SampleMetrics`, in order)."""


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


def engine_for(mc: LoopMc):
    """The :class:`~.sample_engine.Engine` of ``mc`` (sweep grid ``mc.omega``, margins on its
    positive part)."""
    return build_engine(mc.model.closed, mc.model.K, mc.omega)


def certified_hinf(A, B, C, D, eng, *, rtol: float = 1e-4,
                   response=None) -> tuple[float, float, float]:
    """``(upper, lower, w_peak)`` with ``lower <= ||N||inf <= upper = (1 + rtol) lower_0``.

    ``A, B, C, D`` is the stable sample ``N(delta)`` in the coordinates of ``eng.closed``. Its
    own response on the grid of ``eng`` (one Hessenberg reduction, then the compiled
    Hessenberg solve of :func:`mgrs_design.linsys.freqresp_arrays`, about three times cheaper
    here than the LFT of the shared ``N_aug(j w)`` with its 45 channels) locates the peak,
    :func:`~.sample_engine.refine_peak` refines it by further direct solves (``lower`` is a
    value of ``sigma_max(N(j w_peak))``, attained),
    and :func:`~.sample_engine.certify_level` certifies ``upper`` by one Hamiltonian test (a
    few at most); failing that, :func:`mgrs_design.hinf.norm.linf_norm` decides. Every frequency
    response goes through one :class:`mgrs_design.linsys.HessenbergResponse` of the sample
    (``response`` when the caller already has it).
    """
    sig = (response or HessenbergResponse(A, B, C, D)).sigma_max
    s = sig(eng.omega)

    lower, peak = refine_peak(sig, eng.omega, s, xtol=rtol)
    d0 = float(np.linalg.norm(D, 2)) if D.size else 0.0
    if d0 > lower:
        lower, peak = d0, math.inf
    res = certify_level(A, B, C, D, lower, peak, sig, rtol=rtol)
    if res is not None:
        return res[0], res[1], res[2]
    g, wp = linf_norm(A, B, C, D, rtol=rtol / 2)
    lower = max(lower, float(g))
    return (1.0 + rtol) * lower, lower, float(wp) if float(g) >= lower else peak


def sample_metrics(mc: LoopMc, eng, delta) -> SampleMetrics:
    """The metrics of the sample at normalized parameters ``delta`` (``eng`` from
    :func:`engine_for`)."""
    model = mc.model
    cl = eng.closed
    A, B, C, D = cl.at(delta)
    absc = eng.spectral_abscissa(A)
    if not absc < 0:
        return SampleMetrics.unstable(absc)
    resp = HessenbergResponse(A, B, C, D)
    hi, lo, wpk = certified_hinf(A, B, C, D, eng, rtol=mc.rtol, response=resp)
    # the loop gain at the plant input, L = -K G, from the physical part (15 states drag-free)
    M = model.physical.S(delta)
    n, m, ny = model.physical.nstates, model.K[2].shape[0], model.K[1].shape[1]
    Gjw = freqresp_arrays(M[:n, :n], M[:n, n:n + m], M[n:, :n][-ny:], M[n:, n:][-ny:, :m],
                          1j * eng.w_margin)
    Ljw = -eng.Kjw @ Gjw
    dm = disk_margin_input(Gjw, eng.Kjw, eng.w_margin)
    dmg = delay_margin_response(Ljw, eng.w_margin)
    nrows = len(mc.z_rows)
    # the sample's own realization (compiled Hessenberg solve, the side of the q rows): five
    # times cheaper here than the LFT of the shared in-band response
    band = resp.rows(mc.z_rows)

    def rows_response(f):
        return band(2j * math.pi * np.asarray(f, dtype=float))

    idx = in_band_index(rows_response, list(range(nrows)),
                        [mc.row_names[i] for i in mc.z_rows], mc.band_hz, weight=mc.weight,
                        points_per_decade=mc.in_band_points_per_decade)["in_band_index"]
    return SampleMetrics(True, absc, hi, lo, wpk, dm, dmg, float(idx),
                         mc.requirements.met(hi, dm, dmg))


def evaluate_samples(mc: LoopMc, a: int, b: int) -> np.ndarray:
    """The metrics of samples ``a .. b - 1`` as a structured array with :data:`FIELDS`."""
    dtype = [(f, bool if f in ("stable", "meets") else float) for f in FIELDS]
    out = np.zeros(b - a, dtype=dtype)
    eng = engine_for(mc)
    for k in range(a, b):
        out[k - a] = astuple(sample_metrics(mc, eng, mc.deltas[k]))
    return out


def worst_case_search(mc: LoopMc, metrics: np.ndarray, *, starts: int = 3,
                      maxiter: int = 30) -> dict:
    """Seeded, bounded local search of the normalized box for the largest ``||N||inf``.

    From each of the ``starts`` samples with the largest certified norm (``metrics`` from
    :func:`evaluate_samples`), L-BFGS-B (finite-difference gradients, at most ``maxiter``
    iterations, bounds ``[-1, 1]``) maximizes the grid peak of ``sigma_max`` (the engine's LFT
    of the shared grid response: cheap, and a value attained at a grid frequency); an unstable
    point scores ``1e300`` and ends the search. The best point is then certified by
    :func:`certified_hinf`: the result is an attained value, a lower bound of the worst case
    over the box (a local search of a non-convex function can miss the global maximum).

    Returns
    -------
    dict
        ``hinf`` (certified upper end; ``inf`` if unstable), ``stable``, ``evaluations``,
        ``start_indices``, ``parameters`` (physical).
    """
    import scipy.optimize as so

    eng = engine_for(mc)
    cl = eng.closed
    h = np.where(np.isfinite(metrics["hinf"]), metrics["hinf"], np.inf)
    order = np.argsort(-h, kind="stable")[:max(int(starts), 1)]
    count = 0
    found = {"unstable": None}

    def f(x):
        nonlocal count
        count += 1
        A = cl.at(x)[0]
        if not eng.spectral_abscissa(A) < 0:
            found["unstable"] = np.array(x, dtype=float)
            return -1e300
        N = upper_lft(eng.Naug, np.asarray(x, dtype=float)[cl.index], cl.n_delta)
        return -float(np.max(np.linalg.svd(N, compute_uv=False)[:, 0]))

    best_x, best_f = mc.deltas[order[0]], math.inf
    for k in order:
        res = so.minimize(f, mc.deltas[k], method="L-BFGS-B",
                          bounds=[(-1.0, 1.0)] * len(cl.coords.space.names),
                          options={"maxiter": int(maxiter)})
        if found["unstable"] is not None:
            best_x = found["unstable"]
            break
        if res.fun < best_f:
            best_x, best_f = np.asarray(res.x, dtype=float), float(res.fun)
    A, B, C, D = cl.at(best_x)
    stable = bool(eng.spectral_abscissa(A) < 0)
    hinf = (certified_hinf(A, B, C, D, eng, rtol=mc.rtol)[0] if stable
            else math.inf)
    theta = cl.coords.physical(best_x)
    return {"hinf": finite_or_none(hinf), "stable": stable, "evaluations": int(count),
            "start_indices": [int(k) for k in order],
            "parameters": {n: float(v) for n, v in zip(cl.coords.space.names, theta)}}


def default_omega(model: LoopModel, points: int = 60) -> np.ndarray:
    """The sweep grid of the samples: :func:`~.loop_robustness.frequency_grid`."""
    return frequency_grid(model, points)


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
        "max_hinf": finite_or_none(np.max(h)) if S else None,
        "quantiles": {"p50": finite_or_none(q[0]), "p95": finite_or_none(q[1]),
                      "p99": finite_or_none(q[2])},
        "above_bound": int(np.sum(~(h < r.hinf_max))), "bound": float(r.hinf_max),
        "requirements_met": float(np.mean(metrics["meets"])) if S else 0.0,
        "requirements": {"hinf_max": r.hinf_max, "disk_alpha_min": r.disk_alpha_min,
                         "delay_margin_min_s": r.delay_margin_min_s},
        "margins": {"min_disk_alpha": finite_or_none(np.min(metrics["disk_alpha"])) if S else None,
                    "min_delay_margin_s": (finite_or_none(np.min(metrics["delay_margin_s"]))
                                           if S else None)},
        "in_band_index": {"max": finite_or_none(np.nanmax(metrics["in_band_index"]))
                          if S and np.any(stable) else None,
                          "p50": finite_or_none(np.nanquantile(metrics["in_band_index"], 0.5))
                          if S and np.any(stable) else None},
        "worst_case": {"index": k, "hinf": finite_or_none(h[k]) if S else None,
                       "stable": bool(stable[k]) if S else None,
                       "peak_frequency_hz": finite_or_none(metrics["peak_rad_s"][k] / (2 * math.pi))
                       if S else None,
                       "margin": finite_or_none(r.hinf_max - h[k]) if S else None,
                       "parameters": {n: float(v) for n, v in zip(space.names, theta)}},
        "max_spectral_abscissa": (finite_or_none(np.max(metrics["spectral_abscissa"]))
                                  if S else None),
        "ranges": {n: [float(a), float(b)] for n, a, b in zip(space.names, space.lower,
                                                              space.upper)},
        "noise_ranges": {n: [float(a), float(b)] for n, (a, b) in space.noise_ranges.items()},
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
