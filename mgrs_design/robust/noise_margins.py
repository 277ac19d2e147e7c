"""Noise margins: how much louder each noise source may be before each requirement fails.

The loop's closed loop ``N`` maps the normalized exogenous inputs ``[d; n]`` to the weighted
performance outputs ``z`` (:func:`~.perturbed.closed_loop_lft`). The weights are the
specifications' bounds: ``W_d`` and ``W_n`` shape a unit-ASD input into the bounding ASD of the
disturbance and of the sensor noise, and ``W_p``, ``W_pdot``, ``W_u`` are inverses of the
allowed ASDs, so a requirement holds when each of its weighted outputs has ASD ``<= 1``.

Assumption: the normalized inputs are independent, each white with unit ASD (the specified
levels). Then output ``i`` has ``ASD_i(w)^2 = sum_j |N_ij(jw)|^2``. A source ``s`` (a group of
inputs scaled together) grown by ``k`` gives ``rest_i + k^2 src_i`` with ``src_i`` the sum over
the source's columns and ``rest_i`` over the others, so the requirement holds while

    k <= min over w and over the requirement's outputs of sqrt((1 - rest_i) / src_i)

(:func:`source_factors`): ``inf`` where the source does not reach the outputs, ``0`` where the
other sources alone already exceed 1 (the requirement fails at the specified levels). This is a
per-output (diagonal) condition on the output ASDs, not ``||N||inf < 1`` (which bounds every
direction of the output vector at once, and is the stronger design criterion). The minimum is
taken on a frequency grid (:func:`margin_grid`): it can miss a narrow dip between points, so the
factor is an estimate from above at that grid.

Sources (the exogenous inputs grouped, :data:`SOURCE_OF_PREFIX`): ``thruster`` (``d_*``: the
``W_d`` disturbance at the plant input, thrust noise in band and the environmental lines it
covers below the band, the columns ``thruster_noise_scale`` scales in the perturbed plant),
``doss`` (``n_*`` of the drag-free loop) and ``attitude_sensor`` (``n_*`` of the attitude
loops). Requirements (the performance outputs grouped, :data:`REQUIREMENT_OF_PREFIX`):
``r_c_eq18`` (drag-free ``z_e``), ``attitude_eq27`` (attitude ``z_e``: angle and rate),
``angular_acceleration`` (roll/yaw ``z_edot``), ``control`` (``z_u``: the thrust or torque
envelope). The sensitivity outputs ``z_s`` are a robustness shape, not a requirement on a
noise, and are left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mgrs_design.linsys import frequency_grid_rad_s, is_stable

__all__ = ["NoiseMargins", "source_factors", "frequency_response", "group_signals",
           "loop_noise_margins", "ranges_met", "box_noise_margins", "margin_grid",
           "SOURCE_OF_PREFIX",
           "REQUIREMENT_OF_PREFIX", "RANGE_OF_SOURCE", "ASSUMPTION"]

ASSUMPTION = ("independent sources; each normalized exogenous input white with unit ASD at the "
              "specified level; a requirement holds while each of its weighted outputs has "
              "ASD <= 1: ASD_i^2 = sum_j |N_ij|^2, factor = min_w sqrt((1 - rest_i) / src_i)")

SOURCE_OF_PREFIX = {"drag_free": {"d_": "thruster", "n_": "doss"},
                    "pitch": {"d_": "thruster", "n_": "attitude_sensor"},
                    "roll_yaw": {"d_": "thruster", "n_": "attitude_sensor"}}
"""Exogenous-input name prefix -> noise source, per loop."""

REQUIREMENT_OF_PREFIX = {"drag_free": {"z_e_": "r_c_eq18", "z_u_": "control"},
                         "pitch": {"z_e_": "attitude_eq27", "z_u_": "control"},
                         "roll_yaw": {"z_e_": "attitude_eq27", "z_edot_": "angular_acceleration",
                                      "z_u_": "control"}}
"""Performance-output name prefix -> requirement, per loop (``z_s_*`` left out)."""

RANGE_OF_SOURCE = {"thruster": "thruster_noise_scale", "doss": "doss_noise_scale"}
"""The mission file's ``[uncertainty]`` range a source's margin is compared with."""


@dataclass(frozen=True)
class NoiseMargins:
    """Noise margins of one loop.

    Attributes
    ----------
    factors : dict
        ``{source: {requirement: factor}}``, the minimum over the evaluated points (``inf``:
        the source does not reach the requirement; ``0``: already failing).
    points : dict
        ``{point name: {source: {requirement: factor}}}`` at each evaluated point.
    limiting : dict
        ``{source: {requirement: {"point", "frequency_hz"}}}``: where each minimum is reached.
    parameters : dict
        ``{point name: {parameter: physical value}}``.
    """

    factors: dict
    points: dict
    limiting: dict
    parameters: dict = field(repr=False)

    def as_dict(self) -> dict:
        """JSON-safe: an infinite factor is ``None`` (the source does not reach it)."""
        def num(x):
            return float(x) if math.isfinite(x) else None

        return {"assumption": ASSUMPTION,
                "points": {p: {s: {r: num(v) for r, v in d.items()} for s, d in f.items()}
                           for p, f in self.points.items()},
                "limiting": self.limiting, "parameters": self.parameters}


def group_signals(names, prefixes: dict) -> dict:
    """``{group: [indices]}`` of the names starting with each prefix (longest prefix first)."""
    out: dict = {}
    order = sorted(prefixes, key=len, reverse=True)
    for i, n in enumerate(names):
        for p in order:
            if n.startswith(p):
                out.setdefault(prefixes[p], []).append(i)
                break
    return out


def source_factors(N: np.ndarray, sources: dict, requirements: dict) -> tuple[dict, dict]:
    """Factor by which each source may grow before each requirement fails.

    Parameters
    ----------
    N : ndarray, shape (n_w, p, m)
        The closed-loop response from the normalized inputs to the weighted outputs.
    sources, requirements : dict
        ``{name: [column indices]}`` and ``{name: [row indices]}``.

    Returns
    -------
    factors : dict
        ``{source: {requirement: k}}`` with ``k = min sqrt((1 - rest) / src)`` over the
        frequencies and the requirement's rows (``inf`` when ``src == 0`` everywhere, ``0``
        when ``rest >= 1`` somewhere the source cannot help).
    argmin : dict
        ``{source: {requirement: frequency index}}`` of each minimum (``None`` for ``inf``).
    """
    P = np.abs(np.asarray(N)) ** 2
    factors: dict = {}
    where: dict = {}
    for s, cols in sources.items():
        src = P[:, :, cols].sum(axis=2)
        others = [j for j in range(P.shape[2]) if j not in set(cols)]
        rest = P[:, :, others].sum(axis=2)      # summed, not total - src: no cancellation
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.where(src > 0, np.sqrt(np.clip(1.0 - rest, 0.0, None) / src), np.inf)
        k = np.where(rest >= 1.0, 0.0, k)
        factors[s], where[s] = {}, {}
        for r, rows in requirements.items():
            kr = k[:, rows].min(axis=1)
            i = int(np.argmin(kr))
            factors[s][r] = float(kr[i])
            where[s][r] = i if math.isfinite(kr[i]) else None
    return factors, where


def frequency_response(A, B, C, D, omega) -> np.ndarray:
    """``C (jwI - A)^-1 B + D`` at each ``omega`` (n_w x p x m)."""
    n = A.shape[0]
    eye = np.eye(n)
    return np.array([C @ np.linalg.solve(1j * w * eye - A, B) + D if n else D.astype(complex)
                     for w in omega])


def margin_grid(A: np.ndarray, points: int = 400) -> np.ndarray:
    """``0`` and a log grid two decades beyond the closed loop's pole magnitudes (rad/s)."""
    return frequency_grid_rad_s(A, points)


def _at_specification(space, theta) -> np.ndarray:
    theta = np.array(theta, dtype=float)
    for i, n in enumerate(space.names):
        if n.endswith("noise_scale"):
            theta[i] = 1.0
    return theta


def loop_noise_margins(closed, loop: str, exogenous, performance, points: dict, *,
                       grid_points: int = 400, band_hz=None) -> NoiseMargins:
    """The noise margins of one loop at the named parameter points, noise scales at 1.

    Parameters
    ----------
    closed : ClosedLoopLft
    loop : str
    exogenous, performance : sequence of str
        The signal names of ``closed``'s exogenous inputs and performance outputs.
    points : dict
        ``{name: physical parameter vector}`` (e.g. the nominal point and the worst box point
        found); the noise-scale parameters are set to 1 at each, and a point outside the box
        (a nominal sensing delay of 0 below the box's range) is taken at its nearest box point
        (each parameter clipped to its range).
    grid_points : int
        Frequencies of :func:`margin_grid`.
    band_hz : (float, float), optional
        Judge only this band (``grid_points`` log-spaced frequencies in it; the mission's
        requirement band, where the simulator's gates judge the spectra), else the whole axis.
    """
    sources = group_signals(exogenous, SOURCE_OF_PREFIX[loop])
    reqs = group_signals(performance, REQUIREMENT_OF_PREFIX[loop])
    space = closed.coords.space
    per_point, params, freq = {}, {}, {}
    for name, theta in points.items():
        th = _at_specification(space, theta)
        params[name] = {n: float(v) for n, v in zip(space.names, th)}
        th = np.clip(th, space.lower, space.upper)                  # a point of the box
        delta = closed.coords.normalized(th)
        params[name] = {n: float(v) for n, v in zip(space.names, th)}
        A, B, C, D = closed.at(delta)
        if A.size and not is_stable(A):     # unstable: no margin
            per_point[name] = {s: {r: 0.0 for r in reqs} for s in sources}
            freq[name] = {s: {r: None for r in reqs} for s in sources}
            continue
        w = (margin_grid(A, grid_points) if band_hz is None else
             2 * math.pi * np.geomspace(band_hz[0], band_hz[1], grid_points))
        f, idx = source_factors(frequency_response(A, B, C, D, w), sources, reqs)
        per_point[name] = f
        freq[name] = {s: {r: (None if i is None else float(w[i] / (2 * math.pi)))
                          for r, i in d.items()} for s, d in idx.items()}
    factors, limiting = {}, {}
    for s in sources:
        factors[s], limiting[s] = {}, {}
        for r in reqs:
            p = min(per_point, key=lambda q: per_point[q][s][r])
            factors[s][r] = per_point[p][s][r]
            limiting[s][r] = {"point": p, "frequency_hz": freq[p][s][r]}
    return NoiseMargins(factors, per_point, limiting, params)


def ranges_met(factors: dict, ranges: dict) -> dict:
    """Each source's smallest factor against the upper end of its ``*_noise_scale`` range.

    ``ranges`` maps parameter names to ``[low, high]`` (the mission file's noise ranges,
    :attr:`~mgrs_design.robust.uncertainty.ParameterSpace.noise_ranges`). A
    source without a range has ``met = None``. ``all`` is true when every ranged source is met.
    """
    out: dict = {}
    for s, per_req in factors.items():
        k = min(per_req.values()) if per_req else math.inf
        name = RANGE_OF_SOURCE.get(s)
        hi = ranges.get(name, [None, None])[1] if name else None
        out[s] = {"range": name if hi is not None else None,
                  "range_upper": None if hi is None else float(hi),
                  "smallest_factor": float(k) if math.isfinite(k) else None,
                  "limiting_requirement": (min(per_req, key=per_req.get) if per_req else None),
                  "met": None if hi is None else bool(k >= hi)}
    out["all"] = all(v["met"] for v in out.values() if isinstance(v, dict)
                     and v["met"] is not None)
    return out


def box_noise_margins(mc, summary: dict) -> dict:
    """The noise margins of one loop's box (``mc``, a :class:`~.loop_mc.LoopMc`; ``summary``
    its summary so far) at the nominal point and at the worst box point found (the worst-case
    search's point when it ran, else the worst sample), noise scales at 1, and their comparison
    with the mission file's noise ranges.

    Returns
    -------
    dict
        ``noise_margins`` (``{source: {requirement: factor}}``, ``None`` for unbounded),
        ``noise_ranges_met`` (:func:`ranges_met`) and ``noise_margins_detail`` (per point, the
        limiting point and frequency, and ``in_band``: the factors judged in the mission's
        requirement band only, where the simulator's gates judge the spectra).
    """
    from mgrs_design.synthesis.generalized_plant import signal_names

    closed = mc.model.closed
    space = closed.coords.space
    ws = summary.get("worst_case_search")
    worst = ws if ws is not None else summary["worst_case"]
    points = {"nominal": np.array(space.nominal, dtype=float),
              ("worst_case_search" if ws is not None else "worst_sample"):
                  np.array([worst["parameters"][n] for n in space.names], dtype=float)}
    names = signal_names(mc.model.loop, sensitivity=any(n.startswith("z_s_")
                                                        for n in mc.row_names))
    nm = loop_noise_margins(closed, mc.model.loop, names["exogenous"], names["performance"],
                            points)
    band = loop_noise_margins(closed, mc.model.loop, names["exogenous"],
                              names["performance"], points, band_hz=mc.band_hz)

    def js(f):
        return {s: {r: (v if math.isfinite(v) else None) for r, v in d.items()}
                for s, d in f.items()}

    detail = nm.as_dict()
    detail["in_band"] = {"band_hz": [float(x) for x in mc.band_hz], "factors": js(band.factors),
                         "limiting": band.limiting}
    return {"noise_margins": js(nm.factors),
            "noise_ranges_met": ranges_met(nm.factors, space.noise_ranges),
            "noise_margins_detail": detail}
