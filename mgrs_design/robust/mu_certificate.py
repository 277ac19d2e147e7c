"""The mixed-mu certificate of one loop: small M-Delta model, bounds, lower bounds, the file.

:func:`mixed_mu_certificate` is what the Monte Carlo command calls per loop:

1. the closed-loop LFT of the loop, parameters held at a value closed into it
   (:func:`~.lft_reduce.fix_parameters`; by default none) and reduced to its structurally
   reachable and observable part (:func:`~.lft_reduce.reduce_lft`), checked against the directly
   perturbed closed loops at seeded points (:func:`realization_error`, done by the caller that
   has the mission and weights: it needs the models);
2. upper bounds of mu_RS and mu_RP over a frequency grid with the D-G mixed bound where it can
   raise the peak (:mod:`.mu_sweep`), and certified lower bounds at the peak (:mod:`.mu_lower`);
3. the certificate at the level ``peak_mu_rp (1 + margin)``: scalings at listed frequencies
   whose Hamiltonian-test intervals cover the whole axis (:mod:`.certificate`), written by
   :meth:`MuCertificate.write`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from mgrs_design.linsys import frequency_grid_rad_s, is_stable

from mgrs_design.robust.certificate import INTERVAL_ARGUMENT, cover, npz_bytes, write_npz
from mgrs_design.robust.lft_reduce import fix_parameters, reduce_lft, reduction_summary
from mgrs_design.robust.mu_descent import mixed_mu_descent
from mgrs_design.robust.mu_influence import parameter_influence
from mgrs_design.robust.mu_lower import rp_lower, rs_lower_real
from mgrs_design.robust.mu_sweep import realization, sweep

__all__ = ["MuCertificate", "mixed_mu_certificate", "METHOD_MIXED", "fixed_values",
           "noise_at_specification",
           "realization_error", "analysis_grid"]

METHOD_MIXED = ("mixed-mu D-G upper bound (full Hermitian D and G per repeated real scalar, "
                "one full complex performance block) on the reduced M-Delta model, certified "
                "lower bounds, Hamiltonian-interval certificate over the whole frequency axis")


@dataclass(frozen=True)
class MuCertificate:
    """Robust stability and performance of one loop by mixed mu, with the certificate arrays.

    ``max_box_scale_rs = 1 / peak_mu_rs``: the box scaled about its centre (LFT coordinates) by
    less than this is robustly stable. ``max_box_scale_rp``: the largest scaling with mu_RP < 1
    at the analysed frequencies (bisection on the scaled structure at the top frequencies).
    """

    loop: str
    method: str
    nominal_stable: bool
    robust_stability: bool
    robust_performance: bool
    covered: bool
    peak_mu_rs: float
    peak_mu_rs_lower: float
    peak_mu_rp: float
    peak_mu_rp_lower: float
    peak_frequency_rad_s: float
    certified_level: float
    max_box_scale_rs: float
    max_box_scale_rp: float
    channels: dict
    seconds: float
    frequencies_rad_s: np.ndarray = field(repr=False)
    mu_rs: np.ndarray = field(repr=False)
    mu_rp: np.ndarray = field(repr=False)
    mu_rp_complex: np.ndarray = field(repr=False)
    arrays: dict = field(repr=False)
    limiting_parameters: tuple = ()
    lower_bounds_at: tuple = ()

    @property
    def gap_rp(self) -> float:
        return self.peak_mu_rp / self.peak_mu_rp_lower if self.peak_mu_rp_lower > 0 else math.inf

    def as_dict(self) -> dict:
        """The summary figures (JSON-safe: a non-finite number is ``None``; no timings, so the
        summary is byte-identical for the same inputs)."""
        def num(x):
            return float(x) if math.isfinite(x) else None

        return {"method": self.method, "robust_stability": self.robust_stability,
                "robust_performance": self.robust_performance, "covered": self.covered,
                "peak_mu_rs": num(self.peak_mu_rs), "peak_mu_rs_lower": num(self.peak_mu_rs_lower),
                "peak_mu_rp": num(self.peak_mu_rp), "peak_mu_rp_lower": num(self.peak_mu_rp_lower),
                "gap_rp": num(self.gap_rp),
                "peak_frequency_hz": num(self.peak_frequency_rad_s / (2 * math.pi)),
                "certified_level": num(self.certified_level),
                "max_box_scale_rs": num(self.max_box_scale_rs),
                "max_box_scale_rp": num(self.max_box_scale_rp), "channels": self.channels,
                "listed_frequencies": int(self.arrays["frequencies_rad_s"].size),
                "limiting_parameters": [p.as_dict() for p in self.limiting_parameters],
                "mu_over_frequency": self.over_frequency()}

    def over_frequency(self) -> dict:
        """The bounds over the analysed frequencies (ascending): the D-G upper bounds of mu_RS
        and mu_RP, the complex-mu bound of mu_RP (diagonal D, each repeated real scalar as
        independent complex scalars), and the certified lower bounds of mu_RP where they were
        computed (the three frequencies of the largest upper bounds), each with its gap."""
        order = np.argsort(self.frequencies_rad_s)
        hz = self.frequencies_rad_s[order] / (2 * math.pi)
        upper = dict(zip(self.frequencies_rad_s.tolist(), self.mu_rp.tolist()))
        return {"frequency_hz": [float(f) for f in hz],
                "mu_rs_upper": [float(x) for x in self.mu_rs[order]],
                "mu_rp_upper": [float(x) for x in self.mu_rp[order]],
                "mu_rp_complex": [float(x) for x in self.mu_rp_complex[order]],
                "mu_rp_lower": [{"frequency_hz": w / (2 * math.pi), "mu_rp_lower": lo,
                                 "mu_rp_upper": float(upper[w]),
                                 "gap": float(upper[w] / lo) if lo > 0 else None}
                                for w, lo in self.lower_bounds_at]}

    def to_bytes(self) -> bytes:
        """The certificate file's bytes (``certificate.npz``; byte-identical for equal data)."""
        return npz_bytes(self.arrays)

    def write(self, path):
        """Write the certificate file atomically to ``path``."""
        return write_npz(path, self.arrays)


def analysis_grid(A: np.ndarray, points: int = 40) -> np.ndarray:
    """``0`` and a log grid two decades beyond the closed loop's pole magnitudes (rad/s)."""
    return frequency_grid_rad_s(A, points)


def noise_at_specification(space) -> dict:
    """``{name: 1.0}`` for every noise-scale parameter of ``space``: robust performance judged at
    the specified noise levels (the weights are the specifications' bounds)."""
    return {n: 1.0 for n in space.names if n.endswith("noise_scale")}


def fixed_values(coords, fixed: dict | None) -> dict:
    """``{parameter index: normalized value}`` of ``{name: physical value}``."""
    if not fixed:
        return {}
    names = list(coords.space.names)
    theta = np.array(coords.space.nominal, dtype=float)
    out = {}
    for name, value in fixed.items():
        i = names.index(name)
        theta[i] = float(value)
        out[i] = float(coords.normalized(theta)[i])
    return out


def realization_error(reduced, reference, deltas, omega) -> float:
    """Largest relative difference ``||N_red(jw) - N_ref(jw)|| / ||N_ref(jw)||`` over the
    normalized points ``deltas`` and frequencies ``omega``; ``reference(delta)`` returns the
    directly perturbed closed loop ``(A, B, C, D)``."""
    worst = 0.0
    for d in deltas:
        sysr = reduced.at(d)
        sysd = reference(d)
        for w in omega:
            Hs = [S[2] @ np.linalg.solve(1j * w * np.eye(S[0].shape[0]) - S[0], S[1]) + S[3]
                  for S in (sysr, sysd)]
            den = np.linalg.norm(Hs[1], 2)
            worst = max(worst, float(np.linalg.norm(Hs[0] - Hs[1], 2) / max(den, 1e-300)))
    return worst


def _box_scale_rp(real, ws, upper_rp, max_iter: int, steps: int = 10) -> float:
    """Largest ``s`` with the mixed bound of ``M diag(s I, I)`` below 1 at the frequencies
    ``ws`` (bisection on [0, 2] to 2 / 2^steps; bounds are certified, so ``s`` is a scale
    certified at those points)."""
    r = real.n_delta
    if r == 0:
        return math.inf if upper_rp < 1 else 0.0
    Ms = [real.at(w) for w in ws]

    def ok(s):
        for M in Ms:
            Mx = M.copy()
            Mx[:, :r] *= s
            if mixed_mu_descent(Mx, real.structure_rp, max_iter=max_iter).upper >= 1.0:
                return False
        return True

    lo, hi = 0.0, 2.0
    if ok(hi):
        return hi
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def mixed_mu_certificate(closed, *, loop: str = "", fixed: dict | None = None,
                         omega=None, margin: float = 0.01, max_points: int = 200,
                         max_iter: int = 200, box_scale: bool = True,
                         reduce_rtol: float = 1e-12) -> MuCertificate:
    """The mixed-mu certificate of a closed-loop LFT.

    Parameters
    ----------
    closed : ClosedLoopLft or LoopModel
        The closed-loop LFT (a Monte Carlo ``LoopModel`` is accepted: its ``closed``).
    fixed : dict, optional
        ``{parameter name: physical value}`` held fixed (e.g. the noise scales at 1: robust
        performance at the specified noise levels).
    omega : array_like, optional
        Analysis grid (rad/s); :func:`analysis_grid` by default (0 included).
    margin : float
        The certified level is ``peak_mu_rp (1 + margin)`` (the slack that lets each listed
        frequency's scalings hold on an interval around it), or halfway between the peak and 1
        when the peak is below 1 and the margin would reach it.
    max_points : int
        Bound on the listed frequencies of the certificate (``covered`` says whether the
        intervals reached the whole axis).
    max_iter : int
        L-BFGS iterations of each stage of the mixed bound.
    box_scale : bool
        Compute ``max_box_scale_rp`` (a bisection, several bounds per step) and the
        ``limiting_parameters`` (:func:`~.mu_influence.parameter_influence` at the peak
        frequency of the RP bound).
    reduce_rtol : float
        Rank tolerance of the structured reduction.
    """
    t0 = time.perf_counter()
    closed = getattr(closed, "closed", closed)
    if not loop:
        loop = str(getattr(getattr(closed.coords, "space", None), "loop", ""))
    names = list(closed.coords.space.names)
    base = fix_parameters(closed, fixed_values(closed.coords, fixed))
    red = reduce_lft(base, rtol=reduce_rtol)
    real = realization(red)
    nominal = is_stable(real.A)
    w = analysis_grid(real.A) if omega is None else np.asarray(omega, dtype=float)
    if w.size == 0 or w.min() > 0:
        w = np.concatenate([[0.0], w])
    sw = sweep(real, w, max_iter=max_iter)
    pts = sw.sorted()
    ws = np.array([p.w for p in pts])
    mu_rs = np.array([p.rs for p in pts])
    mu_rp = np.array([p.rp for p in pts])
    mu_c = np.array([p.complex_rp for p in pts])
    peak_rp = float(mu_rp.max()) if nominal else math.inf
    peak_rs = float(mu_rs.max()) if nominal else math.inf
    ipk = int(np.argmax(mu_rp))
    # lower bounds: RP at the three highest frequencies, RS at w = 0 (M real there)
    lower_rp = 0.0
    r = real.n_delta
    lower_at = []
    for i in np.argsort(-mu_rp)[:3]:
        M = real.at(ws[i])
        lb = rp_lower(M[:, :r + real.n_exogenous][:r + real.n_performance], r, real.index,
                      n_params=len(names))
        lower_rp = max(lower_rp, lb.value)
        lower_at.append((float(ws[i]), float(lb.value)))
    lower_rs = 0.0
    if r:
        M0 = real.at(0.0)
        lower_rs = rs_lower_real(M0[:r, :r].real, real.index, n_params=len(names)).value
    lower_rp = max(lower_rp, lower_rs)
    level = peak_rp * (1.0 + margin)
    if peak_rp < 1.0 <= level:
        level = 0.5 * (peak_rp + 1.0)      # keep the decision: certify below 1 if it can be
    cov = cover(real, [(p.w, p.D, p.G) for p in pts], level, max_points=max_points,
                max_iter=max_iter) if nominal else None
    top = [ws[i] for i in np.argsort(-mu_rp)[:3]]
    scale_rp = _box_scale_rp(real, top[:2], peak_rp, max_iter) if (box_scale and nominal) else math.nan
    influence = (parameter_influence([real.at(ws[ipk])], real.structure_rp,
                                     real.index, names, max_iter=max_iter)
                 if (box_scale and nominal and r) else ())
    covered = bool(cov is not None and cov.covered)
    arrays = {
        "A": real.A, "B": real.B, "C": real.C, "D": real.D,
        "blocks": real.structure_rp.as_array(),
        "frequencies_rad_s": cov.w if cov else np.zeros(0),
        "Dscale": cov.D if cov else np.zeros((0, 0, 0)),
        "Gscale": cov.G if cov else np.zeros((0, 0, 0)),
        "beta": cov.beta if cov else np.zeros(0),
        "interval_argument": np.array(INTERVAL_ARGUMENT),
        "parameter_index": real.index.astype(np.int64),
        "parameter_names": np.array(names),
    }
    summary = reduction_summary(closed, red, names)
    summary["fixed"] = sorted(fixed) if fixed else []
    return MuCertificate(
        loop, METHOD_MIXED, nominal, nominal and peak_rs < 1.0,
        bool(nominal and covered and level < 1.0), covered, peak_rs, lower_rs, peak_rp,
        lower_rp, float(ws[ipk]), level,
        (1.0 / peak_rs) if peak_rs > 0 else math.inf, scale_rp, summary,
        time.perf_counter() - t0, ws, mu_rs, mu_rp, mu_c, arrays, influence,
        tuple(sorted(lower_at)))
