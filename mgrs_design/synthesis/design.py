"""The design pipeline: inputs -> generalized plant -> H-infinity synthesis -> artifact.

For each loop (``drag_free``, ``pitch``, ``roll_yaw``):

1. :func:`load_inputs` reads the mission file, the thruster geometry (its configuration-matrix
   row l1 norms scale the thrust-noise weights, Sec. 6.2, 6.3) and the loop's weight file;
   every user mistake is an :class:`~mgrs_design.errors.InputError` naming file, table and key.
2. :func:`synthesize` builds P (eq. 22 / 28, :mod:`mgrs_design.synthesis.generalized_plant`), runs
   :func:`mgrs_design.hinf.hinfsyn`, re-certifies ``||F_l(P, K)||inf`` with
   :func:`mgrs_design.hinf.hinfnorm` and closed-loop stability, reduces the controller when the
   weight file has a ``[reduction]`` table (:mod:`mgrs_design.hinf.reduction`; the reduced
   closed loop is certified again and held to the allowed increase), and computes the loop
   metrics with the exported controller (:func:`mgrs_design.analysis.loops.loop_metrics`). Nothing
   is read or written here.
3. :func:`artifact_document` assembles ``mgrs-design/controller/v1`` (continuous and discrete
   controller, continuous P with the Pade delay and the delay-free discrete P (plant by ZOH,
   weights by Tustin), metrics including
   the discrete-loop check, provenance).
4. :func:`design_loops` does 1-3 for several loops *all or nothing*: every input is loaded and
   every design is made and validated before the first file is written, so a bad weight file
   leaves the existing designs untouched.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from mgrs_design.artifact.designset import design_set_files, document_files
from mgrs_design.certification.figures import band_inverse_weight_max, loop_figures
from mgrs_design.errors import ArtifactError, CertificationError, InputError
from mgrs_design.linsys import as_arrays, balance_states, finite_or_none, is_stable, scale_states
from mgrs_design.synthesis.generalized_plant import (LOOPS, generalized_plant, partition,
                                                     partitioned_plant, signal_names)
from mgrs_design.inputs.mission import Mission, load_mission
from mgrs_design.inputs.project import (DESIGNS_DIR, MISSION_FILE, THRUSTER_FILE, WEIGHTS_DIR,
                                        loop_name)
from mgrs_design.shaping import LoopWeights, load_weights

__all__ = ["DesignInputs", "DesignResult", "load_inputs", "synthesize", "artifact_document",
           "design_loops", "weight_file", "MISSION_FILE", "THRUSTER_FILE", "DESIGNS_DIR",
           "band_inverse_weight_max", "scaled_realization", "write_design_set", "DesignWrite",
           "rebuild_failures", "gate_failures"]


def weight_file(loop: str) -> Path:
    """``weights/<loop>.toml``, relative to the repository root (either spelling of the loop)."""
    return WEIGHTS_DIR / f"{loop_name(loop, choices=LOOPS)}.toml"


@dataclass(frozen=True)
class DesignInputs:
    """Everything a design is made from (all files already read and checked).

    Attributes
    ----------
    loop : str
    root : Path
        Repository root (the stored file names are relative to it).
    mission : Mission
    weights : LoopWeights
    row_norms : ndarray, shape (6,)
        Thruster configuration-matrix row l1 norms (forces N/N, torques N m/N).
    files : tuple of Path
        The input files, relative to ``root`` (for the provenance hash).
    """

    loop: str
    root: Path
    mission: Mission
    weights: LoopWeights
    row_norms: np.ndarray
    files: tuple[Path, ...]
    parsed: dict = field(default_factory=dict, compare=False, repr=False)


def load_inputs(loop: str, root: str | Path = ".") -> DesignInputs:
    """Read and check the input files of ``loop`` under ``root``.

    Raises
    ------
    InputError
        For a malformed mission, thruster or weight file (one line: file, table, key).
    """
    from mgrs_design.thrusters import configuration_matrix, load_geometry, row_l1_norms

    from mgrs_design.inputs.config import recording_reads

    root = Path(root)
    loop = loop_name(loop, choices=LOOPS)
    with recording_reads() as parsed:      # provenance = content digest of what is parsed here
        mission = load_mission(root / MISSION_FILE)
        row_norms = np.asarray(row_l1_norms(configuration_matrix(load_geometry(
            root / THRUSTER_FILE))), dtype=float)
        weights = load_weights(root / weight_file(loop), mission, row_norms, loop=loop)
    return DesignInputs(loop, root, mission, weights, row_norms,
                        (MISSION_FILE, THRUSTER_FILE, weight_file(loop)), dict(parsed))


@dataclass(frozen=True)
class DesignResult:
    """A certified continuous design and its analysis (no discretization yet).

    Attributes
    ----------
    inputs : DesignInputs
    P, P_nodelay : control.StateSpace
        Generalized plant with the Pade delay (synthesis) and without it (for the ZOH check).
    K : control.StateSpace
        The exported controller, ``u = K y`` (reduced when the weights ask for it).
    CL : control.StateSpace
        ``F_l(P, K)``.
    gamma : float
        ``||F_l(P, K)||inf`` recomputed by :func:`mgrs_design.hinf.hinfnorm` (exported ``K``).
    peak_frequency_hz : float
    metrics : dict
        JSON-ready figures (see :func:`synthesize`).
    synthesis : object
        The engine's result (bracket, log).
    K_full : control.StateSpace or None
        The full-order controller the engine returned (scaled realization); the same object as
        ``K`` when nothing is reduced.
    """

    inputs: DesignInputs
    P: Any
    P_nodelay: Any
    K: Any
    CL: Any
    gamma: float
    peak_frequency_hz: float
    metrics: dict
    synthesis: Any = field(repr=False)
    K_full: Any = field(default=None, repr=False)


def scaled_realization(sys):
    """``sys`` after an exact diagonal state scaling (powers of 2) that balances its matrices.

    :func:`mgrs_design.linsys.balance_states` of ``[[A, B], [C, 0]]`` (padded square): a similarity
    transformation with power-of-two factors, so the transfer function is unchanged bit for bit
    in exact arithmetic and the rounding of later steps (Tustin, balanced realization, C
    coefficients) is not driven by the SI units' spread of scales.
    """
    import control as ct

    A, B, C, D = as_arrays(sys, name="K")
    if A.shape[0] == 0:
        return sys
    return ct.ss(*scale_states(balance_states(A, B, C, coupling="blocks"), A, B, C), D)


def synthesize(inputs: DesignInputs, *, hinfsyn: Callable | None = None,
               hinfnorm: Callable | None = None, gamma_rtol: float = 1e-4,
               **hinf_options) -> DesignResult:
    """Synthesize, certify and analyse one loop.

    Parameters
    ----------
    inputs : DesignInputs
    hinfsyn, hinfnorm : callable, optional
        The engine (default :func:`mgrs_design.hinf.hinfsyn` and
        :func:`mgrs_design.hinf.hinfnorm`).
    gamma_rtol : float
        Allowed relative disagreement between the engine's gamma and the recomputed norm.
    **hinf_options
        Passed to ``hinfsyn`` (e.g. ``rtol``, ``backoff``).

    Returns
    -------
    DesignResult
        ``metrics`` holds the :func:`~mgrs_design.analysis.loops.loop_metrics` figures
        (``s_bandwidth_hz``, ``t_bandwidth_hz``, ``lower_bound_hz``, ``rate_norm``, ...),
        ``gamma_engine``, the bracket ``gamma_lower``/``gamma_upper`` when the engine gives one,
        (drag-free) ``max_inverse_wp_in_band_m_rthz``, ``controller_states`` (exported),
        ``controller_states_full``, ``gamma_full_order`` and ``reduction`` (``None`` without a
        ``[reduction]`` table, else
        :meth:`~mgrs_design.hinf.reduction.ReductionReport.as_metrics`). Every figure but the
        last three is computed with the exported controller.

    Raises
    ------
    CertificationError
        Closed loop unstable, or the recomputed norm disagrees with the engine's gamma (both on
        the full-order controller); :class:`~mgrs_design.hinf.reduction.ReductionError` (a
        ``CertificationError`` with ``gate`` ``"reduced_stability"`` or ``"reduced_gamma"``)
        when the reduced closed loop is unstable or exceeds the allowed increase.
    """
    spec = inputs.weights.synthesis
    if hinfsyn is None and spec is not None and spec.method != "hinf":
        # the default engine is H-infinity: a D-K weight file is refused here, never ignored
        raise InputError(str(inputs.root / weight_file(inputs.loop)), "[synthesis] method",
                         '"hinf" with this engine (mu-synthesis: '
                         "mgrs_design.robust.dk_design.synthesize_loop)", spec.method)
    if hinfsyn is None or hinfnorm is None:
        from mgrs_design import hinf
        hinfsyn = hinfsyn or hinf.hinfsyn
        hinfnorm = hinfnorm or hinf.hinfnorm
    loop, mission, weights = inputs.loop, inputs.mission, inputs.weights
    Pp = partitioned_plant(loop, mission, weights, delay=True)
    P = Pp.to_statespace()
    P_nodelay = generalized_plant(loop, mission, weights, delay=False)
    res = hinfsyn(Pp, **hinf_options)
    K = scaled_realization(res.K)
    # python-control's closure, independent of the engine's, eq. (22)/(28)
    CL = P.lft(K, Pp.n_control, Pp.n_measurement)
    if not is_stable(CL.A):
        poles = np.linalg.eigvals(np.asarray(CL.A, dtype=float))
        raise CertificationError(f"{loop}: closed loop unstable (pole at "
                                 f"{poles[np.argmax(poles.real)]:.4g} rad/s)")
    gamma, peak = hinfnorm(CL)
    gamma, peak = float(gamma), float(peak)
    g_engine = float(res.gamma)
    if abs(gamma - g_engine) > gamma_rtol * max(gamma, g_engine) and gamma > g_engine:
        raise CertificationError(f"{loop}: engine claims gamma = {g_engine:.6g} but "
                                 f"||F_l(P, K)||inf = {gamma:.6g}")
    K_full, gamma_full = K, gamma
    reduction = None
    if weights.reduction is not None:
        K, CL, gamma, peak, reduction = _reduce(Pp, P, K, CL, gamma, peak,
                                                 weights.reduction, hinfnorm, loop)

    metrics = loop_figures(loop, mission, weights, K, CL, hinfnorm)
    inverse_wp = metrics.pop("max_inverse_wp_in_band")      # the stored key order is kept
    metrics["gamma_engine"] = g_engine
    bracket = getattr(res, "bracket", None)
    if bracket is not None:
        metrics["gamma_lower"], metrics["gamma_upper"] = (finite_or_none(bracket[0]), finite_or_none(bracket[1]))
    metrics["max_inverse_wp_in_band"] = inverse_wp
    metrics["controller_states"] = int(K.nstates)
    metrics["controller_states_full"] = int(K_full.nstates)
    metrics["gamma_full_order"] = float(gamma_full)
    metrics["reduction"] = None if reduction is None else reduction.as_metrics()
    metrics["plant_states"] = int(P.nstates)
    return DesignResult(inputs, P, P_nodelay, K, CL, gamma, peak / (2.0 * math.pi), metrics,
                        res, K_full)


def _reduce(Pp, P, K, CL, gamma_full: float, peak_full: float, spec, hinfnorm, loop: str):
    """The ``[reduction]`` step of :func:`synthesize`: the controller of the selection rule
    (:func:`mgrs_design.hinf.reduction.reduce_controller`), closed again with python-control's
    LFT, its stability and norm recomputed by ``hinfnorm`` and held to the rule
    (:func:`~mgrs_design.hinf.reduction.check_reduction`). Returns ``(K, CL, gamma, peak,
    report)`` of the exported controller."""
    import control as ct

    from mgrs_design.hinf.reduction import check_reduction, reduce_controller

    K_r, report = reduce_controller(Pp, K, gamma_increase_max=spec.gamma_increase_max,
                                    order=spec.order, method=spec.method,
                                    gamma_full=gamma_full)
    if report.order >= int(K.nstates):
        return K, CL, gamma_full, peak_full, report
    K = scaled_realization(ct.ss(*K_r))
    CL = P.lft(K, Pp.n_control, Pp.n_measurement)
    stable = is_stable(CL.A)
    gamma, peak = (hinfnorm(CL) if stable else (math.inf, math.nan))
    check_reduction(report, stable=stable, gamma=float(gamma), where=loop)
    return K, CL, float(gamma), float(peak), report


def _abcd(sys) -> dict:
    return {k: np.asarray(getattr(sys, k), dtype=float) for k in "ABCD"}


def artifact_document(result: DesignResult, *, version: str | None = None) -> dict:
    """The ``mgrs-design/controller/v1`` document of a design (see the artifact contract).

    Discretizes the controller (Tustin at the mission rate plus the mission's output delay, in
    the exported realization) and the delay-free generalized plant (physical part by ZOH,
    weights by Tustin: :func:`~mgrs_design.synthesis.generalized_plant.generalized_plant_discrete`), checks
    the discrete loop with
    :func:`mgrs_design.certification.gate.verify_discrete_loop` and stores its figures in ``metrics``.
    """
    from mgrs_design import __version__
    from mgrs_design.artifact import CONVENTION, SCHEMA_NAME, inputs_sha256, loop_dt
    from mgrs_design.certification.gate import verify_discrete_loop
    from mgrs_design.synthesis.discretize import controller_discrete
    from mgrs_design.synthesis.generalized_plant import DISCRETE_METHOD, generalized_plant_discrete

    inp = result.inputs
    loop, mission = inp.loop, inp.mission
    sens = inp.weights.w_s is not None
    names = signal_names(loop, sensitivity=sens)
    part = partition(loop, sensitivity=sens)
    dt = loop_dt(mission, loop)
    K = _abcd(result.K)
    Kd = controller_discrete(K["A"], K["B"], K["C"], K["D"], dt,
                             delay_samples=mission.sampling.delay_samples)
    # physical plant by zero-order hold (held commands: exact), weights by Tustin (they are
    # frequency-domain specifications; see interconnect.generalized_plant_discrete)
    Pd = {**_abcd(generalized_plant_discrete(loop, mission, inp.weights, dt)),
          "dt": float(dt), "method": DISCRETE_METHOD}
    digest, per_file = inputs_sha256(inp.files, inp.root, parsed=inp.parsed or None)
    doc = {
        "schema": SCHEMA_NAME,
        "loop": loop,
        "convention": CONVENTION,
        "gamma": float(result.gamma),
        "peak_frequency_hz": float(result.peak_frequency_hz),
        "generalized_plant": {
            **_abcd(result.P), **part,
            "inputs": list(names["exogenous"]) + list(names["control"]),
            "outputs": list(names["performance"]) + list(names["measurement"]),
        },
        "generalized_plant_discrete": Pd,
        "controller": {
            "inputs": list(names["controller_inputs"]),
            "outputs": list(names["controller_outputs"]),
            "continuous": K,
            "discrete": Kd,
        },
        "metrics": dict(result.metrics),
        "provenance": {"inputs_sha256": digest, "input_files": per_file,
                       "version": version or __version__},
    }
    doc["metrics"].update(verify_discrete_loop(doc))
    doc["metrics"].update(_margins_and_index(result, doc))
    return doc


def _margins_and_index(result: DesignResult, doc: dict) -> dict:
    """``margins`` (:func:`mgrs_design.margins.margin_metrics`), their worst figures, and the
    in-band index of the ``z_e`` rows (:func:`mgrs_design.analysis.inband.in_band_index`)."""
    from mgrs_design.linsys import FrequencyEvaluator
    from mgrs_design.margins import margin_metrics, margin_summary
    from mgrs_design.analysis.inband import in_band_index

    names = signal_names(result.inputs.loop, sensitivity=result.inputs.weights.w_s is not None)
    margins = margin_metrics(doc)
    # rtol=0: the batched Hessenberg path (backward stable at each frequency)
    idx = in_band_index(FrequencyEvaluator(result.CL, rtol=0), range(len(names["measurement"])),
                        names["performance"], result.inputs.mission.requirements.band_hz,
                        weight=result.inputs.weights.w_p.magnitude,
                        peak_frequency_hz=result.peak_frequency_hz)
    return {"margins": margins, **margin_summary(margins), **idx}


def design_loops(loops: Iterable[str], root: str | Path = ".", *, write: bool = True,
                 progress: Callable[[Iterable], Iterable] | None = None,
                 synthesizer: Callable | None = None,
                 **synth_options) -> list[tuple[DesignResult, dict, tuple[Path, Path] | None]]:
    """Design several loops, all or nothing.

    Every input file is loaded and checked first; then every loop is synthesized, certified and
    turned into a validated document; only then are the files written. Any error before the
    writing stage leaves ``designs/`` untouched.

    Parameters
    ----------
    loops : iterable of str
    root : path-like
        Repository root.
    write : bool
        Write the JSON and header files (``False``: compute and validate only).
    progress : callable, optional
        Wraps the loop iterator (e.g. ``tqdm``); the caller decides whether to show it.
    synthesizer : callable, optional
        ``synthesizer(inputs, **synth_options) -> DesignResult`` (default :func:`synthesize`;
        the weight file's ``[synthesis] method`` dispatch sits in a layer above,
        :func:`mgrs_design.robust.dk_design.synthesize_loop`).
    **synth_options
        Passed to ``synthesizer``.

    Returns
    -------
    list of (DesignResult, document, (json path, header path) or None)

    Notes
    -----
    The synthesis runs with BLAS limited to one thread (``threadpoolctl``, scoped to this call,
    no global state), as every command does, so an in-process design has the command's bytes.
    """
    from threadpoolctl import threadpool_limits

    root = Path(root)
    loops = list(loops)
    inputs = [load_inputs(loop, root) for loop in loops]      # all InputErrors come first
    it = progress(inputs) if progress is not None else inputs
    made = []
    # one BLAS thread, scoped to the call (the CLI's rule): the same bytes whatever limit the
    # caller or OPENBLAS_NUM_THREADS sets; the caller's limit is back on return
    with threadpool_limits(limits=1, user_api="blas"):
        for inp in it:
            result = (synthesizer or synthesize)(inp, **synth_options)
            doc = artifact_document(result)
            document_files(doc, inp.mission, root)      # validated before anything is written
            made.append((result, doc))
    if not write:
        return [(result, doc, None) for result, doc in made]
    writes = write_design_set([doc for _, doc in made], root)
    return [(result, doc, (w.json_path, w.header_path)) for (result, doc), w in zip(made, writes)]


@dataclass(frozen=True)
class DesignWrite:
    """What :func:`write_design_set` did with one loop's files.

    Attributes
    ----------
    loop : str
    json_path, header_path : Path
    written : bool
        False when the committed files were kept byte for byte: made from the same inputs and
        equivalent to the recomputed design (:func:`mgrs_design.certification.equivalence.design_equivalence`).
    reason : str
        Why they were kept or written (``inputs changed: ...``, ``the design differs: ...``,
        ``new``, ``equivalent ...``).
    """

    loop: str
    json_path: Path
    header_path: Path
    written: bool
    reason: str


def _kept(doc: dict, texts: tuple[str, str], ddir: Path) -> tuple[tuple[bytes, bytes] | None, str]:
    """The committed bytes of ``doc``'s loop when they may stay as they are, and why."""
    from mgrs_design.artifact import Design, header_text
    from mgrs_design.certification.equivalence import design_equivalence

    jpath = ddir / f"{doc['loop']}.json"
    try:
        old_json, old_h = jpath.read_bytes(), jpath.with_suffix(".h").read_bytes()
        stored = json.loads(old_json)
    except (OSError, ValueError):
        return None, "new" if not jpath.exists() else "the committed file is unreadable"
    fresh = json.loads(texts[0])
    if not isinstance(stored, dict) or stored.get("provenance") != fresh["provenance"]:
        was = stored.get("provenance", {}) if isinstance(stored, dict) else {}
        old = was.get("input_files", {}) if isinstance(was, dict) else {}
        changed = sorted(k for k, v in fresh["provenance"]["input_files"].items()
                         if (old.get(k) if isinstance(old, dict) else None) != v)
        return None, "inputs changed: " + (", ".join(changed) or "provenance")
    try:
        same_header = header_text(Design.from_document(stored, jpath)).encode("utf-8") == old_h
        eq = design_equivalence(stored, fresh)
    except (ArtifactError, ValueError, KeyError, TypeError, np.linalg.LinAlgError) as exc:
        # a committed file our reader refuses is rewritten, not trusted
        return None, f"the committed file does not read as a design ({type(exc).__name__})"
    if not same_header:
        return None, "the committed header is not the one its JSON generates"
    if not eq.equivalent:
        return None, "the design differs: " + "; ".join(map(str, eq.differences[:2]))
    return (old_json, old_h), eq.summary().split(": ", 1)[1]


def write_design_set(docs: Sequence[dict], root: str | Path = ".") -> list[DesignWrite]:
    """Commit the JSON and header of every document as one output set, keeping equivalent ones.

    A loop whose committed files were made from the same inputs (``provenance``) and are
    equivalent to the recomputed design (:func:`mgrs_design.certification.equivalence.design_equivalence`:
    the same systems and figures to their documented tolerances, as another CPU's BLAS makes
    them) keeps its files byte for byte; when every loop is kept nothing is written at all.
    Otherwise the set is committed with :func:`mgrs_design.artifact.outputset.commit_set`: the
    other declared loops' current files are carried over, and a failure, Ctrl-C or kill at any
    moment leaves either the entire previous ``designs/`` or the entire new one.

    Returns
    -------
    list of DesignWrite
        One per document, saying whether its files were written and why.
    """
    from mgrs_design.artifact.designset import certificate_members, set_members
    from mgrs_design.artifact import LOOPS as DECLARED
    from mgrs_design.artifact.outputset import MANIFEST_NAME, commit_set, load_manifest

    ddir = Path(root) / DESIGNS_DIR
    files = design_set_files(docs)
    out, changed = [], False
    for doc in docs:
        loop = doc["loop"]
        jname, hname = f"{loop}.json", f"{loop}.h"
        kept, reason = _kept(doc, (files[jname], files[hname]), ddir)
        if kept is not None:
            files[jname], files[hname] = kept
        changed |= kept is None
        out.append(DesignWrite(loop, ddir / jname, ddir / hname, kept is None, reason))
    if not changed:
        try:
            listed = load_manifest(ddir)["files"]
        except ArtifactError:
            listed = None
        if listed is not None and all(
                listed.get(n) == hashlib.sha256(b).hexdigest() for n, b in files.items()):
            return out
        out = [DesignWrite(w.loop, w.json_path, w.header_path, True,
                           f"{w.reason}; {MANIFEST_NAME} rewritten") for w in out]
    # the committed certificates are carried as they are (listed): check refuses one whose
    # design changed (it names the design's sha256), and `mgrs-design certify` renews it
    members = set_members(DECLARED) + certificate_members(DECLARED)
    commit_set(ddir, files, carry=[m for m in members if m not in files],
               keep_other_files=True)
    return out


def rebuild_failures(root: str | Path, loops: Iterable[str], *,
                     synthesizer: Callable | None = None) -> list[str]:
    """Lines where a committed design is not equivalent to its re-synthesis from the current
    inputs (:func:`mgrs_design.certification.equivalence.design_equivalence`), naming each
    quantity and both values; the last digits may follow the CPU's BLAS kernels (another CPU is
    not a failure). ``check --rebuild``; ``synthesizer`` as :func:`design_loops`."""
    from mgrs_design.certification.equivalence import design_equivalence

    root = Path(root)
    made = design_loops(loops, root, write=False, synthesizer=synthesizer)
    files = design_set_files([doc for _, doc, _ in made])
    fails = []
    for _, doc, _ in made:
        path = root / DESIGNS_DIR / f"{doc['loop']}.json"
        try:
            stored = json.loads(path.read_bytes())
        except (OSError, ValueError) as exc:
            found = "no file" if isinstance(exc, FileNotFoundError) else "an unreadable file"
            fails.append(f"{path}: rebuild: expected a design equivalent to the one "
                         f"re-synthesized from the current inputs, found {found}; "
                         "run mgrs-design design all")
            continue
        eq = design_equivalence(stored, json.loads(files[path.name]))
        for diff in eq.differences:
            fails.append(f"{path}: rebuild: {diff}; run mgrs-design design all")
    return fails


def gate_failures(made, root: str | Path) -> list[str]:
    """``check``'s gate (:func:`mgrs_design.certification.gate.design_failures`) on what
    :func:`design_loops` returned (``made``), from exactly the bytes that would be written
    under the project folder ``root``: one line per failure, empty when every design passes."""
    from mgrs_design.artifact.io import Design
    from mgrs_design.certification.gate import design_failures

    files = design_set_files([doc for _, doc, _ in made])
    fails = []
    for result, doc, _ in made:
        jpath = Path(root) / DESIGNS_DIR / f"{doc['loop']}.json"
        design = Design.from_document(json.loads(files[jpath.name]), jpath)
        more, _ = design_failures(design, root=None, mission=result.inputs.mission,
                                  header=files[jpath.with_suffix(".h").name].encode("utf-8"),
                                  h_path=jpath.with_suffix(".h"),
                                  margins=doc["metrics"].get("margins"))
        fails += more
    return fails
