"""Certification of an exported design: the gate ``check`` and ``design`` both run.

* the discrete loop gate (:func:`verify_discrete_loop`): the plant discretized by zero-order
  hold, closed with the exported discrete controller (delay register included), must be
  stable; its discrete ``||N_d||inf`` is computed by the Hamiltonian solver and cross-checked by
  a frequency sweep, and stored in the artifact's ``metrics``;
* the whole gate on one parsed design (:func:`design_failures`, :func:`check_design`): the
  closed loop rebuilt from the file, ``||N||inf < 1`` by the engine's Hamiltonian method and,
  independently, by SLICOT AB13DD (:func:`second_norm`), the stored gamma, staleness, the
  discretization, the discrete loop, the C header, and the stability margins *recomputed from
  the file's matrices* (:func:`mgrs_design.margins.margin_metrics`) against the mission's
  ``[margins]`` requirements and against the stored ``metrics.margins``, and every other
  stored figure recomputed or held to what it summarizes (:mod:`mgrs_design.certification.figures`).

The whole set (:func:`check_design_set`: every declared loop, the manifest, each loop's mixed-mu
certificate (:mod:`mgrs_design.certification.mu_gate`), optionally the rebuild) is what
``mgrs-design check`` runs; ``commands/check.py`` is its command line.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from mgrs_design.errors import ArtifactError

from mgrs_design.synthesis.discretize import discretization_failures
from mgrs_design.linsys import PartitionedPlant, is_stable, lft, spectral_abscissa
from mgrs_design.certification.figures import FIGURE_RTOL_DEFAULT, figure_failures
from mgrs_design.certification.independent_norm import discrete_hinfnorm, second_norm, sweep_peak

__all__ = ["verify_discrete_loop", "discrete_hinfnorm", "sweep_peak", "design_failures",
           "check_design", "check_design_set", "SetCheck", "second_norm", "margin_gate_failures", "GAMMA_RTOL_DEFAULT",
           "DISCRETE_RTOL_DEFAULT", "NORM_CROSS_RTOL_DEFAULT", "MARGIN_RTOL_DEFAULT",
           "FIGURE_RTOL_DEFAULT"]

GAMMA_RTOL_DEFAULT = 1e-7
"""Relative agreement asked between a stored norm and its recomputation: the width of the
bracket the recomputation certifies (:func:`mgrs_design.hinf.hinfnorm` at ``rtol=1e-7``). The
recomputation runs on the bit-identical matrices read back from the file (``repr`` floats); on
the same machine it reproduces the stored value exactly, but another BLAS (another CPU's
OpenBLAS kernels) takes another path through the bisection and may land anywhere in that
bracket: measured 1.05e-9 on roll/yaw between the AVX-512 machine that wrote the committed set
of 16 Dec 2026 and an AVX2 one. Both values lie in brackets of that width above the true norm,
so they agree to it; an edit of the 7th significant digit (at least 1e-7 relative) still
fails."""

DISCRETE_RTOL_DEFAULT = 1e-9
"""Agreement of the stored and recomputed discrete controller, relative to the largest entry of
the recomputed ``[A B; C D]``, after both are brought to one sign convention for their states
(:func:`mgrs_design.synthesis.discretize.sign_canonical`: a balanced realization is unique only up to the sign of each state,
and another BLAS may flip one)."""

NORM_CROSS_RTOL_DEFAULT = 1e-6
"""Relative agreement asked between the engine's ``||N||inf`` (Hamiltonian bisection,
:func:`mgrs_design.hinf.hinfnorm`) and the independent value of :func:`second_norm` (the larger
of SLICOT AB13DD, asked for ``1e-10`` relative, and a refined frequency sweep). The engine
certifies its norm to ``1e-7`` relative (``hinfnorm(rtol=1e-7)``; on the committed set the two
agree to 1e-14 .. 8.7e-8); 1e-6 leaves room for that and for the sweep's refinement on a sharp
peak, and still fails an engine that is off in the 6th digit."""

MARGIN_RTOL_DEFAULT = 1e-6
"""Relative agreement asked between every stored ``metrics.margins`` number and its
recomputation from the file's matrices. The recomputation runs the same code on the
bit-identical matrices, so it reproduces the stored values to rounding; the refinements of the
margin computation stop at ``1e-9`` relative in frequency, and 1e-6 leaves room for another
BLAS while failing any edit of a stored margin beyond its 6th digit."""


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


# --------------------------------------------------------------------------------------------
# the gate on one design file
# --------------------------------------------------------------------------------------------

def _agree(a: float, b: float, rtol: float) -> bool:
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def _norm_cross_failure(name: str, what: str, engine: float, other: tuple[float, str],
                        rtol: float) -> list[str]:
    value, method = other
    if _agree(engine, value, rtol):
        return []
    return [f"{name}: second norm method: {what} by the engine's Hamiltonian method = "
            f"{engine!r}, by {method} = {value!r}; they disagree by "
            f"{abs(engine - value) / max(abs(engine), abs(value)):.3g} > {rtol:g} (relative)"]


def _margin_disagreements(stored, fresh, rtol: float, where: str = "metrics.margins"):
    """Paths where the stored margins differ from the recomputed ones (first few)."""
    out: list[str] = []
    if isinstance(fresh, dict):
        if not isinstance(stored, dict):
            return [f"{where}: expected an object, found {type(stored).__name__}"]
        for k, v in fresh.items():
            out += _margin_disagreements(stored.get(k, _MISSING), v, rtol, f"{where}.{k}")
        return out
    if isinstance(fresh, list):
        if not isinstance(stored, list) or len(stored) != len(fresh):
            return [f"{where}: expected a list of {len(fresh)} entries, found "
                    f"{len(stored) if isinstance(stored, list) else type(stored).__name__}"]
        for i, (a, b) in enumerate(zip(stored, fresh)):
            out += _margin_disagreements(a, b, rtol, f"{where}[{i}]")
        return out
    if stored is _MISSING:
        return [f"{where}: missing, recomputed {fresh!r}"]
    if isinstance(fresh, str) or fresh is None or stored is None:
        return [] if stored == fresh else [f"{where}: stored {stored!r}, recomputed {fresh!r}"]
    if (isinstance(stored, bool) or not isinstance(stored, (int, float))
            or not _agree(float(stored), float(fresh), rtol)):
        return [f"{where}: stored {stored!r}, recomputed {fresh!r}"]
    return []


_MISSING = object()


def margin_gate_failures(design, requirements, *, margins: dict | None = None,
                         margin_rtol: float = MARGIN_RTOL_DEFAULT) -> list[str]:
    """The margins gate: recompute every margin from the file and hold it to the requirements.

    Parameters
    ----------
    design : Design
        A parsed design; its margins are recomputed from ``design.raw`` (the generalized plants
        and controllers in the file, :func:`mgrs_design.margins.margin_metrics`).
    requirements : MarginRequirements or None
        The mission's ``[margins]``; None skips the requirement test (the recomputation is
        still compared with the stored margins).
    margins : dict, optional
        Margins already computed from exactly these matrices (``design``'s pre-write gate, which
        has just computed them); default: recompute.
    margin_rtol : float
        See :data:`MARGIN_RTOL_DEFAULT`.

    Returns
    -------
    list of str
        One line per margin below its requirement (naming the loop, continuous or discrete,
        the channel, the margin, the value and the requirement), and one line when the stored
        ``metrics.margins`` disagree with the recomputation.
    """
    from mgrs_design.margins import margin_failures, margin_metrics

    name = str(design.path)
    fresh = margin_metrics(design.raw) if margins is None else margins
    fails = []
    if requirements is not None:
        fails += [f"{name}: margin: {line}"
                  for line in margin_failures({"margins": fresh}, requirements, design.loop)]
    bad = _margin_disagreements(design.metrics.get("margins", _MISSING), fresh, margin_rtol)
    if bad:
        more = f" (and {len(bad) - 3} more)" if len(bad) > 3 else ""
        fails.append(f"{name}: metrics.margins disagree with the margins recomputed from the "
                     f"file's matrices (rtol {margin_rtol:g}): {'; '.join(bad[:3])}{more}")
    return fails


def design_failures(design, *, root: Path | None, mission, header: bytes | None,
                    h_path: Path, gamma_rtol: float = GAMMA_RTOL_DEFAULT,
                    discrete_rtol: float = DISCRETE_RTOL_DEFAULT,
                    norm_cross_rtol: float = NORM_CROSS_RTOL_DEFAULT,
                    margin_rtol: float = MARGIN_RTOL_DEFAULT, margins: dict | None = None,
                    figure_rtol: float = FIGURE_RTOL_DEFAULT):
    """The gate on one parsed design (shared by ``check`` and ``design``'s pre-write gate).

    Parameters
    ----------
    design : Design
    root : Path or None
        Repository root for the staleness check (None skips it).
    mission : Mission
        The ``[sampling]`` table the design must match and the ``[margins]`` requirements.
    header : bytes or None
        The header file's bytes (None: the header is missing).
    h_path : Path
        Header path for messages.
    gamma_rtol, discrete_rtol, norm_cross_rtol, margin_rtol : float
        See :data:`GAMMA_RTOL_DEFAULT`, :data:`DISCRETE_RTOL_DEFAULT`,
        :data:`NORM_CROSS_RTOL_DEFAULT`, :data:`MARGIN_RTOL_DEFAULT`.
    margins : dict, optional
        Passed to :func:`margin_gate_failures`.
    figure_rtol : float
        Every other stored figure recomputed (:func:`mgrs_design.certification.figures.figure_failures`,
        :data:`~mgrs_design.certification.figures.FIGURE_RTOL_DEFAULT`).

    Returns
    -------
    failures : list of str
    summary : str
    """
    from mgrs_design.artifact.designset import header_mismatch, sampling_mismatch
    from mgrs_design.artifact.io import stale_inputs
    from mgrs_design.hinf import hinfnorm, is_stable

    name = str(design.path)
    fails: list[str] = []
    if design.path.stem != design.loop:
        fails.append(f"{name}: loop {design.loop!r} stored under the name {design.path.name!r}")
    P = design.P.to_statespace()
    K = design.K.to_statespace()
    N = P.lft(K, design.n_control, design.n_measurement)
    stable = bool(is_stable(N.A))
    norm = math.inf
    if not stable:
        fails.append(f"{name}: closed loop F_l(P, K) is unstable")
    else:
        norm, _ = hinfnorm(N)
        norm = float(norm)
        if not norm < 1.0:
            fails.append(f"{name}: ||F_l(P, K)||inf = {norm:.6g} is not below 1")
        if not _agree(norm, design.gamma, gamma_rtol):
            fails.append(f"{name}: gamma in the file {design.gamma!r} disagrees with the "
                         f"recomputed ||F_l(P, K)||inf = {norm!r} (rtol {gamma_rtol:g})")
        fails += _norm_cross_failure(name, "||F_l(P, K)||inf", norm,
                                     second_norm(N.A, N.B, N.C, N.D), norm_cross_rtol)
    stale = stale_inputs(design, root) if root is not None else []
    if stale:
        fails.append(f"{name}: stale: {', '.join(stale)} changed since the design was made; "
                     "run mgrs-design design all")
    why = sampling_mismatch(design, mission)
    if why:
        fails.append(why)
        stale = stale or ["[sampling]"]
    fails += discretization_failures(design, discrete_rtol)
    disc = verify_discrete_loop(design)
    if not disc["discrete_stable"]:
        fails.append(f"{name}: the discrete loop (ZOH plant, exported controller) is unstable "
                     f"(spectral radius {disc['discrete_spectral_radius']:.6g})")
    else:
        stored = design.metrics.get("discrete_gamma")
        if (not isinstance(stored, (int, float)) or isinstance(stored, bool)
                or not _agree(float(disc["discrete_gamma"]), float(stored), gamma_rtol)):
            fails.append(f"{name}: metrics.discrete_gamma {stored!r} disagrees with the "
                         f"recomputed discrete ||N_d||inf = {disc['discrete_gamma']!r}")
        P_d, K_d, dt = _blocks(design)
        fails += _norm_cross_failure(name, "discrete ||N_d||inf",
                                     float(disc["discrete_gamma"]),
                                     second_norm(*lft(P_d, K_d), dt), norm_cross_rtol)
    fresh_margins = None
    if stable and disc["discrete_stable"]:
        from mgrs_design.margins import margin_metrics

        fresh_margins = margin_metrics(design.raw) if margins is None else margins
        fails += margin_gate_failures(design, getattr(mission, "margins", None),
                                      margins=fresh_margins, margin_rtol=margin_rtol)
    else:
        fails.append(f"{name}: margin: not computed (a loop is unstable)")
    P_d, K_d, dt = _blocks(design)
    fails += figure_failures(design, root=root, disc=disc, loop_d=(*lft(P_d, K_d), dt),
                             fresh_margins=fresh_margins, CL=N, gamma=norm,
                             current=not stale, gamma_rtol=gamma_rtol,
                             figure_rtol=figure_rtol)
    if header is None:
        fails.append(f"{h_path}: header missing; run mgrs-design design all")
    else:
        why = header_mismatch(design, header, h_path)
        if why:
            fails.append(why)
    dg = disc["discrete_gamma"]
    summary = (f"{name}: gamma = {norm:.4f} (file {design.gamma:.4f}), stable = {stable}, "
               f"discrete gamma = {dg if dg is None else format(dg, '.4g')}, margins met, "
               f"inputs {'stale' if stale else 'current'}")
    return fails, summary


def _read(path: Path) -> bytes | None:
    """The file's bytes, None when missing; a directory or unreadable file is ArtifactError."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        return None
    except IsADirectoryError:
        raise ArtifactError(f"{path}: <file>: expected a file, found a directory") from None
    except OSError as exc:
        raise ArtifactError(f"{path}: <file>: expected a readable file, found "
                            f"<{exc.strerror or exc}>") from None


def check_design(path: Path, root: Path, mission, *, gamma_rtol: float = GAMMA_RTOL_DEFAULT,
                 manifest: dict | None = None, **kw):
    """Check one design file and its header (each read once).

    Parameters
    ----------
    manifest : dict, optional
        ``{file name: sha256}`` of the set's manifest; the JSON and header bytes must match it.
    **kw
        Further tolerances of :func:`design_failures`.

    Returns
    -------
    failures : list of str
    summary : str

    Raises
    ------
    ArtifactError
        The file is missing, unreadable, corrupt or of another schema.
    """
    from mgrs_design.artifact.io import design_from_bytes

    path = Path(path)
    data = _read(path)
    if data is None:
        raise ArtifactError(f"{path}: expected a design file, found none; run mgrs-design design all")
    h_path = path.with_suffix(".h")
    header = _read(h_path)
    design = design_from_bytes(data, path)
    fails: list[str] = []
    if manifest is not None:
        for p, raw in ((path, data), (h_path, header)):
            want = manifest.get(p.name)
            if raw is None:
                continue
            got = hashlib.sha256(raw).hexdigest()
            if want is None:
                fails.append(f"{p}: content digest: not listed in SHA256SUMS; run make "
                             "designs")
            elif got != want:
                fails.append(f"{p}: content digest: expected sha256 {want[:16]}... from "
                             f"SHA256SUMS, found {got[:16]}... (changed after it was "
                             "written); run mgrs-design design all")
    more, summary = design_failures(design, root=root, mission=mission, header=header,
                                    h_path=h_path, gamma_rtol=gamma_rtol, **kw)
    return fails + more, summary


@dataclass(frozen=True)
class SetCheck:
    """The gate over a design set (:func:`check_design_set`).

    Attributes
    ----------
    status : int
        0 every check passed, 1 a check failed, 2 a design file is unreadable.
    report : dict
        ``designs``, ``loops`` (per loop ``file``, ``verdict`` ``pass``/``fail``/``missing``/
        ``unreadable``, ``failures``, ``summary`` or ``error``), the set's own ``failures``
        and, with a rebuild, ``rebuild`` (``pass``/``fail``).
    failed : list of str
        The failed requirements of the verdict: each loop that did not pass, then the set's
        failures.
    summary : str
        What passed (the verdict's summary).
    """

    status: int
    report: dict
    failed: list
    summary: str


def check_design_set(root: Path, mission, loops, *, rebuild: Callable | None = None,
                     on_line: Callable[[str, str], None] = lambda kind, line: None,
                     certificates: bool = True, **tolerances) -> SetCheck:
    """Check every declared loop's design in ``<root>/designs`` (:func:`check_design`).

    Parameters
    ----------
    root : Path
        The project folder.
    mission : Mission
    loops : sequence of str
        The declared loops; a missing one fails.
    rebuild : callable, optional
        ``rebuild(root, loops) -> list of str``: the lines where a committed design is not
        equivalent to its re-synthesis (:func:`mgrs_design.synthesis.design.rebuild_failures`).
    on_line : callable
        ``on_line(kind, line)`` as each result is known, ``kind`` one of ``"ok"``, ``"fail"``
        and ``"error"`` (an unreadable file).
    certificates : bool
        Also run the certificate gates on each loop's ``<loop>.certificate.npz``
        (:func:`mgrs_design.certification.mu_gate.certificate_check`: "mu certificate",
        "robust performance"); each loop's report then holds ``certificate``.
    **tolerances
        ``gamma_rtol``, ``norm_cross_rtol``, ``margin_rtol``, ``figure_rtol`` of
        :func:`check_design` (the defaults of this module).

    Returns
    -------
    SetCheck
    """
    from mgrs_design.artifact.outputset import load_manifest
    from mgrs_design.certification.mu_gate import certificate_check

    ddir = Path(root) / "designs"
    report: dict = {"designs": str(ddir), "loops": {}, "failures": []}

    def fail(line, loop=None):
        on_line("fail", line)
        (report["loops"][loop]["failures"] if loop else report["failures"]).append(line)

    def result(status):
        failed = [f"{loop}: {e['verdict']}" + (f" ({len(e['failures'])} failure"
                                               f"{'s' if len(e['failures']) != 1 else ''})"
                                               if e["failures"] else "")
                  for loop, e in report["loops"].items() if e["verdict"] != "pass"]
        n_ok = sum(e["verdict"] == "pass" for e in report["loops"].values())
        summary = (f"{n_ok} of {len(loops)} designs pass every check"
                   + ("" if certificates else " (mu certificates not checked)")
                   + (", and the rebuild" if report.get("rebuild") == "pass" else ""))
        return SetCheck(status, report, failed + report["failures"], summary)

    if not any((ddir / f"{loop}.json").exists() for loop in loops):
        fail(f"{ddir}: no designs yet: run mgrs-design design all")
        return result(1)
    status, manifest = 0, None
    try:
        manifest = load_manifest(ddir)["files"]
    except ArtifactError as exc:
        fail(f"content digest: {exc}")
        status = 1
    for loop in loops:
        path = ddir / f"{loop}.json"
        entry = report["loops"][loop] = {"file": str(path), "verdict": "fail", "failures": []}
        if not path.exists() and not path.is_symlink():
            fail(f"{path}: missing: every declared loop ({', '.join(loops)}) needs its design; "
                 "run mgrs-design design all", loop)
            entry["verdict"] = "missing"
            status = max(status, 1)
            continue
        try:
            fails, summary = check_design(path, root, mission, manifest=manifest, **tolerances)
        except ArtifactError as exc:
            on_line("error", str(exc))
            entry["verdict"], entry["error"] = "unreadable", str(exc)
            status = 2
            continue
        if certificates:
            cert = certificate_check(ddir, loop, manifest)
            entry["certificate"] = cert.as_dict()
            fails, summary = fails + cert.failures, f"{summary}; {cert.summary}"
        for line in fails:
            fail(line, loop)
        if fails:
            status = max(status, 1)
        else:
            entry["verdict"], entry["summary"] = "pass", summary
            on_line("ok", summary)
    if rebuild is not None:
        fails = rebuild(root, loops)
        report["rebuild"] = "fail" if fails else "pass"
        for line in fails:
            fail(line)
        if fails:
            status = max(status, 1)
        else:
            on_line("ok", f"rebuild: every design in {ddir} is equivalent to its re-synthesis "
                    "from the current inputs (mgrs_design.certification.equivalence)")
    return result(status)
