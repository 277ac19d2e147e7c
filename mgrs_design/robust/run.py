"""One robustness run of a project, as ``mgrs-design mc`` does it, from Python.

:func:`robustness_run` loads the project's mission file, its uncertainty model and its
verified designs, samples the model's box of each loop (:func:`build_loop_mc`,
:func:`~.loop_mc.evaluate_samples` in fixed chunks on the chosen executor), summarizes it
(:func:`~.loop_mc.summarize_loop`), optionally searches for the worst case, certifies the whole
box (:func:`mixed_box_certificate`, or :func:`box_certificate`), computes the noise margins
(:func:`~.noise_margins.box_noise_margins`), applies the pass/fail rule of the model
(:func:`loop_passed`, :func:`loop_failures`) and, when asked, writes each loop's output set.
It returns a :class:`RobustnessRun`; nothing is printed (``progress`` receives one line per stage).

The models of what varies (:data:`~.uncertainty.MODELS`): ``"mission"`` (every loop, the
``[uncertainty]`` table; a sample must be stable, ``||N||inf < 1`` and meet the ``[margins]``
disk and delay margins) and ``"paper"`` (the drag-free loop over the Sec. 6.2 box; the paper's
claim: every sample stable and ``||N||inf < 1``, eq. 23). Either way, with a certificate, robust
stability and robust performance over the whole box must be certified for the loop to pass.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from mgrs_design.errors import InputError
from mgrs_design.robust.uncertainty import MODELS

__all__ = ["LoopRun", "RobustnessRun", "RunVerdict", "robustness_run", "build_loop_mc",
           "box_certificate", "mixed_box_certificate", "claimed_certificate",
           "loop_passed", "loop_failures", "LOOPS", "OUTPUT_MEMBERS", "CERTIFICATES"]

LOOPS = ("drag_free", "pitch", "roll_yaw")

CERTIFICATES = ("mixed", "complex", "none")
"""The certificates :func:`robustness_run` can ask for: the mixed-mu D-G certificate at the
specified noise levels, written as ``certificate.npz`` (:func:`mixed_box_certificate`), the
complex-mu bound (:func:`box_certificate`), or none."""

OUTPUT_MEMBERS = ("samples.csv", "summary.json", "certificate.npz", "mc_*.png")
"""The files of one loop's output set (``fnmatch`` patterns)."""


@dataclass(frozen=True)
class LoopRun:
    """One loop's result.

    Attributes
    ----------
    loop : str
    mc : LoopMc
        What the samples were evaluated with (model, samples, grids, requirements).
    metrics : ndarray
        One row per sample, the fields :data:`~.loop_mc.FIELDS`.
    summary : dict
        The JSON-ready summary (``summary.json``), ``passed`` included.
    failed : tuple of str
        Each failed requirement with its count of samples (empty when the loop passed).
    """

    loop: str
    mc: object = field(repr=False)
    metrics: np.ndarray = field(repr=False)
    summary: dict = field(repr=False)
    failed: tuple = ()

    @property
    def passed(self) -> bool:
        return bool(self.summary["passed"])


@dataclass(frozen=True)
class RunVerdict:
    """PASS or FAIL of a run: ``failed`` names each failed requirement (prefixed by its loop
    when the run has several), ``summary`` says what was met, ``note`` what the certificates
    say (robust performance certified or not, per loop), stated on both verdicts."""

    passed: bool
    failed: tuple
    summary: str
    note: str = ""


@dataclass(frozen=True)
class RobustnessRun:
    """The result of :func:`robustness_run`: ``loops`` maps each loop name to its
    :class:`LoopRun`, in the order run."""

    model: str
    samples: int
    seed: int
    root: Path
    loops: dict

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.loops.values())

    @property
    def verdict(self) -> RunVerdict:
        many = len(self.loops) > 1
        failed = tuple(f"{name}: {f}" if many else f for name, r in self.loops.items()
                       for f in r.failed)
        cert = _certificate_phrase(self.loops)
        # on a FAIL line the note states only what the failed list does not already say
        said = {name for name, r in self.loops.items()
                if any("robust performance not certified" in f for f in r.failed)}
        note = (cert if self.passed else
                _certificate_phrase({n: r for n, r in self.loops.items() if n not in said},
                                    many=many, empty=""))
        if self.passed:
            what = ("every sample stable and ||N||inf < 1, as Sec. 6.2 states,"
                    if self.model == "paper" else "every requirement met")
            summary = f"{what} in {self.samples} of {self.samples} samples; {cert}"
        else:
            n_bad = sum(not r.passed for r in self.loops.values())
            summary = f"{n_bad} of {len(self.loops)} loops failed; {cert}"
        return RunVerdict(self.passed, failed, summary, note)


def _certificate_phrase(loops: dict, *, many: bool | None = None,
                        empty: str = "no certificate asked") -> str:
    """What the certificates say: robust performance certified or not, per loop (each named
    when ``many``, default: when there are several)."""
    many = len(loops) > 1 if many is None else many
    parts = []
    for name, r in loops.items():
        c = r.summary.get("certificate")
        if c is None:
            continue
        mu = c.get("peak_mu_rp")
        state = "certified" if c["robust_performance"] else "not certified"
        parts.append(f"{name + ' ' if many else ''}{state} (peak mu_RP {_fmt(mu)})")
    if not parts:
        return empty
    return "robust performance " + ", ".join(parts)


def build_loop_mc(loop: str, mission, uncertainty, weights, design, samples: int, seed: int,
                  rtol: float = 1e-4, *, model: str = "mission"):
    """The :class:`~.loop_mc.LoopMc` of one loop: the box of ``model``
    (:func:`~.uncertainty.model_space`), the closed-loop and physical LFTs with the design's
    controller, the seeded samples, the sweep grid and the requirements of the model."""
    from mgrs_design.artifact.io import loop_dt
    from mgrs_design.synthesis.generalized_plant import signal_names
    from mgrs_design.robust.loop_mc import LoopMc, Requirements, default_omega, draw_deltas
    from mgrs_design.robust.loop_robustness import LoopModel
    from mgrs_design.robust.perturbed import closed_loop_lft, physical_lft
    from mgrs_design.robust.uncertainty import model_space

    space = model_space(loop, mission, uncertainty, model)
    K = design.K.abcd()
    closed = closed_loop_lft(loop, mission, weights, space, K)
    lm = LoopModel(loop, closed, physical_lft(loop, mission, space), K)
    names = signal_names(loop, sensitivity=weights.w_s is not None)
    if model == "paper":            # Sec. 6.2: stability and eq. (23) only
        req = Requirements(1.0, None, None)
    else:
        req = Requirements(1.0, float(mission.margins.disk_input_alpha),
                           float(mission.margins.delay_margin_samples) * loop_dt(mission, loop))
    return LoopMc(lm, draw_deltas(len(space.names), samples, seed), default_omega(lm),
                  tuple(mission.requirements.band_hz), tuple(range(len(names["measurement"]))),
                  tuple(names["performance"]), weights.w_p.magnitude, req, rtol)


def box_certificate(mc) -> dict:
    """The certificate over the whole box of ``mc`` (JSON-ready):
    :func:`~.loop_robustness.certify_complex` on :func:`~.loop_robustness.frequency_grid`,
    with the performance level it certifies (:func:`~.loop_robustness.robust_gain_complex`;
    ``None`` when not finite)."""
    from mgrs_design.robust.loop_robustness import (certify_complex, frequency_grid,
                                                    robust_gain_complex)

    cert = certify_complex(mc.model.closed, frequency_grid(mc.model))
    out = cert.as_dict()
    beta, w_beta = robust_gain_complex(mc.model.closed, cert)
    out["robust_gain"] = beta if math.isfinite(beta) else None
    out["robust_gain_frequency_hz"] = w_beta / (2 * math.pi) if math.isfinite(w_beta) else None
    return out


def mixed_box_certificate(mc, folder: Path | None = None) -> tuple[dict, bytes]:
    """The mixed-mu certificate of ``mc``'s box at the specified noise levels, verified.

    :func:`~.mu_certificate.mixed_mu_certificate` with every noise scale fixed at 1
    (:func:`~.mu_certificate.noise_at_specification`; the paper's box has none), its file's
    bytes checked by the independent routine of :func:`claimed_certificate` before anything is
    written or claimed.

    Returns
    -------
    summary : dict
        :meth:`~.mu_certificate.MuCertificate.as_dict` plus ``robust_performance_bound`` (what
        the bound said), ``verified``, ``verified_level``, ``verification_failures`` (at most
        five) and ``file`` (``<folder>/certificate.npz``, ``None`` without a folder).
    data : bytes
        The ``certificate.npz`` bytes.
    """
    from mgrs_design.robust.mu_certificate import mixed_mu_certificate, noise_at_specification

    space = mc.model.closed.coords.space
    cert = mixed_mu_certificate(mc.model, loop=mc.model.loop,
                                fixed=noise_at_specification(space))
    out, data = claimed_certificate(cert, folder)
    out["fixed_at_specification"] = sorted(noise_at_specification(space))
    return out, data


def claimed_certificate(cert, folder: Path | None = None) -> tuple[dict, bytes]:
    """What may be claimed of ``cert`` (a :class:`~.mu_certificate.MuCertificate`): its file's
    bytes checked by :func:`~mgrs_design.artifact.mu_certificate_check.verify_certificate` (an
    independent routine reading the file alone), ``robust_performance`` true only when the
    bound says so and the file verifies. Returns the summary (see
    :func:`mixed_box_certificate`) and the bytes."""
    import tempfile

    from mgrs_design.artifact.mu_certificate_check import verify_certificate

    data = cert.to_bytes()
    with tempfile.TemporaryDirectory() as tmp:          # certified before written
        path = Path(tmp) / "certificate.npz"
        path.write_bytes(data)
        v = verify_certificate(path)
    out = cert.as_dict()
    out["robust_performance_bound"] = bool(cert.robust_performance)
    out["robust_performance"] = bool(cert.robust_performance and v.valid
                                     and v.robust_performance)
    out["verified"] = bool(v.valid)
    out["verified_level"] = v.level if math.isfinite(v.level) else None
    out["verification_failures"] = list(v.failures[:5])
    out["file"] = None if folder is None else str(Path(folder) / "certificate.npz")
    return out, data


def _search_ok(ws, req) -> bool:
    return ws["stable"] and ws["hinf"] is not None and ws["hinf"] < req.hinf_max


def loop_passed(summary: dict, req) -> bool:
    """The pass rule of one loop: every sample meets every requirement, the worst-case search
    (when run) stays stable and below ``hinf_max``, and the certificate (when asked) proves
    robust stability and robust performance."""
    ws, c = summary.get("worst_case_search"), summary.get("certificate")
    return bool(summary["requirements_met"] == 1.0 and (ws is None or _search_ok(ws, req))
                and (c is None or (c["robust_stability"] and c["robust_performance"])))


def loop_failures(summary: dict, metrics: np.ndarray, req) -> list[str]:
    """Each failed requirement of one loop's run, with its count of samples."""
    n = summary["samples"]
    out = []
    if summary["stable"] < n:
        out.append(f"closed-loop stability not met in {n - summary['stable']} of {n} samples")
    counts = [(f"||N||inf < {req.hinf_max:g}", int(np.sum(~(metrics["hinf"] < req.hinf_max))))]
    if req.disk_alpha_min is not None:
        counts.append((f"disk margin alpha >= {req.disk_alpha_min:g}",
                       int(np.sum(~(metrics["disk_alpha"] >= req.disk_alpha_min)))))
    if req.delay_margin_min_s is not None:
        counts.append((f"delay margin >= {req.delay_margin_min_s:.4g} s",
                       int(np.sum(~(metrics["delay_margin_s"] >= req.delay_margin_min_s)))))
    out += [f"{name} not met in {k} of {n} samples" for name, k in counts if k]
    ws = summary.get("worst_case_search")
    if ws is not None and not _search_ok(ws, req):
        out.append(f"worst-case search ||N||inf {_fmt(ws['hinf'])} (stable {ws['stable']})")
    c = summary.get("certificate")
    if c is not None:
        if not c["robust_stability"]:
            out.append(f"robust stability not certified (peak mu_RS {_fmt(c['peak_mu_rs'])})")
        if not c["robust_performance"]:
            out.append(f"robust performance not certified (peak mu_RP {_fmt(c['peak_mu_rp'])})")
        if c.get("verified") is False:
            out.append("certificate file refused by the independent check: "
                       + "; ".join(c["verification_failures"][:2]))
    return out or ["a requirement (see the summary)"]


def _fmt(x) -> str:
    return "n/a" if x is None else (f"{x:.6g}" if isinstance(x, float) and math.isfinite(x)
                                    else str(x))


def _loops(loop) -> tuple[str, ...]:
    if isinstance(loop, str):
        name = loop.replace("-", "_")
        if name == "all":
            return LOOPS
        if name in LOOPS:
            return (name,)
        raise InputError("argument", "loop", f"one of {', '.join(LOOPS)} or all", loop)
    return tuple(n for x in loop for n in _loops(x))


def _count(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InputError("argument", name, f"an integer >= {minimum}", value)
    return int(value)


def robustness_run(project=None, loop="drag_free", *, model: str = "mission",
                   samples: int = 10000, seed: int = 0, jobs: int = 1, executor: str = "local",
                   scheduler=None, search: bool = False, certificate: bool | str = "mixed",
                   rtol: float = 1e-4, out=None, figures=None,
                   progress: Callable[[str], None] | None = None,
                   on_loop: Callable[[LoopRun, Path | None], None] | None = None
                   ) -> RobustnessRun:
    """Monte Carlo robustness of the committed designs of a project over a model of what varies.

    Parameters
    ----------
    project : str or Path, optional
        The project folder; default the nearest parent of the current directory holding
        ``weights/mission.toml`` (:func:`mgrs_design.inputs.project.find_root`).
    loop : str or sequence of str
        ``"drag_free"``, ``"pitch"``, ``"roll_yaw"`` or ``"all"`` (every loop of ``model``).
    model : {"mission", "paper"}
        What varies (:data:`~mgrs_design.robust.uncertainty.MODELS`); ``"paper"`` covers the
        drag-free loop only.
    samples, seed : int
        Samples per loop (>= 1) and the seed of :func:`numpy.random.default_rng` (>= 0).
    jobs, executor, scheduler
        Local worker processes, ``"local"`` or ``"dask"``, the Dask scheduler address
        (:func:`~mgrs_design.robust.executors.map_chunks`); the results do not depend on them.
    search : bool
        Also run the worst-case search from the worst samples
        (:func:`~mgrs_design.robust.loop_mc.worst_case_search`).
    certificate : {"mixed", "complex", "none"} or bool
        How to certify the whole box (:data:`CERTIFICATES`; ``True`` is ``"mixed"``, ``False``
        ``"none"``): ``"mixed"`` writes ``certificate.npz`` into the loop's set
        (:func:`mixed_box_certificate`), ``"complex"`` is the complex-mu bound
        (:func:`box_certificate`); with ``"none"`` only the samples (and the search) decide.
    rtol : float
        Relative width of each certified ``||N||inf`` bracket.
    out : mapping, path or callable, optional
        Where to write each loop's output set (``samples.csv``, ``summary.json``, with the
        mixed certificate ``certificate.npz`` and, with ``figures``, ``mc_<loop>.png``):
        ``{loop: folder}``, a folder (``<out>/<loop>/``), or
        ``out(root, loops) -> {loop: folder}``, called after the inputs are verified and before
        any sample is evaluated. ``None`` writes nothing.
    figures : callable, optional
        Draws each loop's figure into its output set, called as ``figures(path, metrics,
        requirements=..., title=..., loop=..., certificate=...)`` (``certificate``: the
        summary's) and returning the path written
        (``mgrs-design mc`` passes :func:`mgrs_design.plots.robustness.loop_figure`; this
        layer draws nothing itself). None draws none.
    progress : callable, optional
        ``progress(line)``, one line per stage.
    on_loop : callable, optional
        ``on_loop(loop_run, folder)`` after each loop (its set written).

    Returns
    -------
    RobustnessRun
        ``verdict`` is the pass/fail of the run, ``loops[name].summary`` each loop's summary.

    Raises
    ------
    InputError
        A bad argument, a bad ``[uncertainty]`` table, a loop the model does not cover.
    ArtifactError
        A stale or tampered design, an output folder in the way.

    Examples
    --------
    The paper's Sec. 6.2 check on the drag-free loop of a project folder (200 samples; writes
    nothing)::

        >>> import mgrs_design as mg                                      # doctest: +SKIP
        >>> run = mg.robustness_run("path/to/project", model="paper", samples=200,
        ...                         certificate=False)                    # doctest: +SKIP
        >>> run.verdict.passed, run.loops["drag_free"].summary["max_hinf"]  # doctest: +SKIP
        (True, 0.80...)
    """
    from mgrs_design.artifact.designset import load_design_set
    from mgrs_design.artifact.io import canonical_json
    from mgrs_design.artifact.outputset import commit_set, scratch
    from mgrs_design.synthesis.design import load_inputs
    from mgrs_design.inputs.project import MISSION_FILE, find_root
    from mgrs_design.robust.executors import map_chunks
    from mgrs_design.robust.loop_mc import (evaluate_samples, metrics_csv, summarize_loop,
                                            worst_case_search)
    from mgrs_design.robust.noise_margins import box_noise_margins
    from mgrs_design.robust.uncertainty import load_uncertainty, model_space

    say = progress or (lambda line: None)
    if model not in MODELS:
        raise InputError("argument", "model", f"one of {', '.join(MODELS)}", model)
    samples, seed = _count(samples, "samples", 1), _count(seed, "seed", 0)
    certificate = ({True: "mixed", False: "none"}[certificate]
                   if isinstance(certificate, bool) else certificate)
    if certificate not in CERTIFICATES:
        raise InputError("argument", "certificate", f"one of {', '.join(CERTIFICATES)}",
                         certificate)
    loops = MODELS[model][1] if loop == "all" else _loops(loop)
    root = find_root(None if project is None else str(project))
    # every input verified before any work: a bad table or a stale design is one line
    uncertainty = (load_uncertainty(root / MISSION_FILE) if model == "mission"
                   else None)
    inputs = {name: load_inputs(name, root) for name in loops}
    mission = inputs[loops[0]].mission
    for name in loops:
        model_space(name, mission, uncertainty, model)
    designs = load_design_set(root / "designs", mission, root, loops=loops)
    sets = _out_sets(out, root, loops)
    results = {}
    for name in loops:
        design = designs[name]
        mc = build_loop_mc(name, mission, uncertainty, inputs[name].weights, design, samples,
                           seed, rtol, model=model)
        say(f"{name}: {samples} samples over {len(mc.model.closed.coords.space.names)} "
            f"parameters ({mc.model.closed.n_delta} LFT channels)")
        metrics = np.concatenate(map_chunks(evaluate_samples, mc, samples, executor=executor,
                                            jobs=jobs, scheduler=scheduler))
        summary = {"loop": name, "design_gamma": float(design.gamma),
                   "design_inputs_sha256": design.inputs_sha256}
        if model != "mission":
            summary["model"] = model
            summary["claim"] = ("Sec. 6.2: every sample stable and ||N||inf < 1"
                                if model == "paper" else None)
        summary.update(summarize_loop(mc, metrics, seed=seed))
        say(f"{name}: {summary['requirements_met']:.4f} of the samples meet every requirement")
        if search:
            summary["worst_case_search"] = worst_case_search(mc, metrics)
            say(f"{name}: worst-case search ||N||inf {summary['worst_case_search']['hinf']}")
        folder = sets.get(name)
        files = {}
        if certificate == "mixed":
            summary["certificate"], files["certificate.npz"] = mixed_box_certificate(mc, folder)
        else:
            summary["certificate"] = box_certificate(mc) if certificate == "complex" else None
        if summary["certificate"] is not None:
            c = summary["certificate"]
            say(f"{name}: certificate peak mu_RS {_fmt(c['peak_mu_rs'])}, "
                f"mu_RP {_fmt(c['peak_mu_rp'])}, robust performance "
                f"{'certified' if c['robust_performance'] else 'not certified'}")
        summary.update(box_noise_margins(mc, summary))
        summary["passed"] = loop_passed(summary, mc.requirements)
        failed = () if summary["passed"] else tuple(loop_failures(summary, metrics,
                                                                  mc.requirements))
        result = LoopRun(name, mc, metrics, summary, failed)
        if folder is not None:
            files.update({"samples.csv": metrics_csv(mc, metrics),
                          "summary.json": canonical_json(summary)})
            if figures is not None:     # the figure belongs to the set: rendered aside first
                what = ("the Sec. 6.2 box" if model == "paper" else "the uncertainty model")
                with scratch(folder) as tmp:
                    fig = figures(tmp / f"mc_{name}.png", metrics,
                                  requirements=mc.requirements,
                                  title=f"{name} Monte Carlo over {what}: "
                                        f"{samples} samples, seed {seed}", loop=name,
                                  certificate=summary["certificate"])
                    files[fig.name] = fig.read_bytes()
            commit_set(folder, files, owns=OUTPUT_MEMBERS)
            say(f"{name}: wrote {folder}")
        results[name] = result
        if on_loop is not None:
            on_loop(result, folder)
    return RobustnessRun(model, samples, seed, root, results)


def _out_sets(out, root: Path, loops) -> dict:
    if out is None:
        return {}
    if callable(out):
        out = out(root, loops)
    if isinstance(out, (str, os.PathLike)):
        return {name: Path(out) / name for name in loops}
    if isinstance(out, Mapping):
        return {name: Path(out[name]) for name in loops if name in out}
    raise InputError("argument", "out", "a folder, a mapping loop -> folder or a callable", out)
