"""``mgrs-design check [--root DIR] [--rebuild] [--json]``: the ||N||inf < 1 gate over the set.

Every loop the project declares (``drag_free``, ``pitch``, ``roll_yaw``) must have its
``designs/<loop>.json`` and ``designs/<loop>.h``; a missing one fails. For each design, read
from the bytes on disk (each file read once), then, independently of the numbers stored in it:

* content digest: the sha256 of the JSON and of the header must be those recorded in
  ``designs/SHA256SUMS`` (the output-set manifest written with the set);
* rebuild P and K from the file and close ``N = F_l(P, K)``; check that N is stable;
* recompute ``||N||inf`` with :func:`mgrs_design.hinf.hinfnorm`; require it below 1 and equal to
  the file's ``gamma`` within ``--gamma-rtol`` (relative);
* compare ``provenance.input_files`` with the current files, and the sample time and delay with
  the mission's ``[sampling]`` table (a stale design fails, naming the change, "run make
  designs");
* discretization: recompute ``controller.discrete`` from ``controller.continuous`` by the
  documented method (Tustin at ``dt``, the stored realization, ``delay_samples`` of output
  delay, :func:`mgrs_design.synthesis.discretize.controller_discrete`) and require every matrix to agree
  within ``DISCRETE_RTOL_DEFAULT`` times the largest entry of the recomputed ``[A B; C D]``;
* close the discrete loop (:func:`mgrs_design.certification.gate.verify_discrete_loop`): it must be
  stable, and its ||N_d||inf must equal the recorded ``metrics.discrete_gamma``;
* the C header must equal the header regenerated from the JSON, byte for byte;
* a second, independent norm method: every ``||N||inf`` (continuous and discrete) is also
  computed by SLICOT AB13DD and must agree with the engine's within
  ``NORM_CROSS_RTOL_DEFAULT`` (relative);
* the margins gate: every stability margin (loop-at-a-time gain, phase and delay margins at
  each actuator and sensor channel, the input disk margin), continuous and discrete, is
  recomputed from the file's generalized plants and controllers and must meet the mission's
  ``[margins]`` requirements (one line per failure naming the loop, the channel, the margin,
  the value and the requirement); the stored ``metrics.margins`` must agree with the
  recomputation within ``MARGIN_RTOL_DEFAULT``;
* every other stored figure (bandwidths, peaks and their frequencies, the in-band index,
  N_rate, the discrete loop's figures, state counts, flags, the full-order figures against the
  reduction rule, ``provenance.version``) recomputed or held to what it summarizes
  (:mod:`mgrs_design.certification.figures`, ``FIGURE_RTOL_DEFAULT``).
* the certificate gates (:mod:`mgrs_design.certification.mu_gate`), unless
  ``--no-certificate``: "mu certificate", ``designs/<loop>.certificate.npz`` present, listed in
  ``SHA256SUMS``, bound to the design on disk (the sha256 of ``designs/<loop>.json``: a
  certificate made for an earlier design is stale, "run mgrs-design certify LOOP") and
  re-verified from the file alone by the independent verifier (numpy eigenvalues only); and
  "robust performance", the verified bound of mu_RP over the whole mission box below 1. Each
  loop's line (and ``certificate`` in ``--json``) reports robust stability, robust performance
  and the verified peak mu_RP (and, from the file's robust-stability part, mu_RS) upper bound.

The certification itself is :mod:`mgrs_design.certification.gate` (:func:`~mgrs_design.certification.gate.check_design_set`
over the set, :func:`~mgrs_design.certification.gate.check_design` per loop, the same gate ``design`` runs
before it writes); this module is its command line.

``--rebuild`` also re-synthesizes every loop in memory from the current input files and
requires each committed design to be *equivalent* to the result
(:func:`mgrs_design.certification.equivalence.design_equivalence`: the same controllers and closed loops as
systems, every stored figure within the tolerance its conditioning gives), so that a design set
made on another CPU passes; a failure names the quantity and both values.

The project folder is ``--root`` or else the nearest parent of the current directory holding
``weights/mission.toml`` (:func:`mgrs_design.inputs.project.find_root`).

``--json`` prints one JSON object on stdout: ``passed``, ``status`` (the exit status),
``designs``, ``loops`` (per loop its ``file``, ``verdict`` ``pass``/``fail``/``missing``/
``unreadable``, its ``failures``, its ``certificate`` (``file``, ``verdict``
``verified``/``missing``/``stale``/``refused``, ``robust_stability``, ``robust_performance``,
``peak_mu_rp_upper``, ``peak_mu_rs_upper``, ``frequencies``) and, when it passes, its
``summary``; ``error`` when unreadable), the set's own ``failures`` (content digests) and, with ``--rebuild``, ``rebuild``.
The ``ok`` and ``FAIL`` lines go to stderr.

Exit status: 0 all pass, 1 a check failed, 2 a design file is corrupt (unreadable or invalid).
"""

from __future__ import annotations

import sys

from mgrs_design.commands._argtypes import add_root_option, project_of, relative_tolerance

__all__ = ["register", "run", "check_design", "design_failures", "GAMMA_RTOL_DEFAULT",
           "DISCRETE_RTOL_DEFAULT", "NORM_CROSS_RTOL_DEFAULT", "MARGIN_RTOL_DEFAULT"]

_FROM_CERTIFY = ("check_design", "design_failures", "GAMMA_RTOL_DEFAULT",
                 "DISCRETE_RTOL_DEFAULT", "NORM_CROSS_RTOL_DEFAULT", "MARGIN_RTOL_DEFAULT")


def __getattr__(name):
    # the certification (numpy, scipy, python-control) is imported only when used, so that
    # the CLI starts fast and a Ctrl-C during start-up is one line
    if name in _FROM_CERTIFY:
        from mgrs_design.certification import gate as certify
        return getattr(certify, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def register(subparsers) -> None:
    p = subparsers.add_parser("check", help="re-verify every designs/*.json (the ||N||inf < 1 "
                              "and margins gate)", description="Re-verify the design set: every "
                              "declared loop present, content digests, closed-loop stability and "
                              "||N||inf < 1 recomputed from the file (and by SLICOT AB13DD), the "
                              "stored gamma, input-file staleness, the discretization, the "
                              "discrete loop, the C header, every stability margin against "
                              "the mission's [margins], and each design's mixed-mu certificate "
                              "(designs/<loop>.certificate.npz, re-verified from the file; "
                              "robust performance over the mission box). Exit 0 all pass, 1 a "
                              "check failed, 2 a design file is corrupt.")
    add_root_option(p)
    p.add_argument("--gamma-rtol", type=relative_tolerance, default=None,
                   help="relative agreement of stored and recomputed norms (default "
                        "mgrs_design.certification.gate.GAMMA_RTOL_DEFAULT, 1e-7)")
    p.add_argument("--norm-rtol", type=relative_tolerance, default=None,
                   help="relative agreement of the engine's norm and the second method's "
                        "(SLICOT AB13DD / sweep; default "
                        "mgrs_design.certification.gate.NORM_CROSS_RTOL_DEFAULT, 1e-6)")
    p.add_argument("--margin-rtol", type=relative_tolerance, default=None,
                   help="relative agreement of stored and recomputed margins (default "
                        "mgrs_design.certification.gate.MARGIN_RTOL_DEFAULT, 1e-6)")
    p.add_argument("--figure-rtol", type=relative_tolerance, default=None,
                   help="relative agreement of every other stored figure and its recomputation "
                        "(default mgrs_design.certification.figures.FIGURE_RTOL_DEFAULT, 1e-6)")
    p.add_argument("--rebuild", action="store_true",
                   help="also re-synthesize every loop in memory and require each committed design "
                        "to be equivalent to it (same systems, every figure within its "
                        "tolerance; docs/export.md)")
    p.add_argument("--no-certificate", action="store_false", dest="certificates",
                   help="skip the mu certificate and robust performance gates (the design "
                        "gate alone, as design runs it before it writes)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object on stdout (the verdict and failures of each "
                        "loop and of the set); messages stay on stderr")
    p.set_defaults(func=run)


def run(args) -> int:
    """Check ``designs/`` holding its lock shared (``artifact.setlock``): a ``design`` run
    committing meanwhile waits, so every file checked belongs to one set and a set being
    replaced is never reported as tampered with."""
    from mgrs_design.artifact.outputset import reading
    from mgrs_design.synthesis.design import DESIGNS_DIR

    with reading(project_of(args).root / DESIGNS_DIR):
        return _run(args)


def _run(args) -> int:
    from mgrs_design.artifact.io import LOOPS
    from mgrs_design.certification.gate import (FIGURE_RTOL_DEFAULT, GAMMA_RTOL_DEFAULT,
                                                MARGIN_RTOL_DEFAULT, NORM_CROSS_RTOL_DEFAULT,
                                                check_design_set)
    from mgrs_design.robust.dk_design import rebuild_failures
    from mgrs_design.inputs.mission import load_mission
    from mgrs_design.commands._verdict import emit, verdict

    def given(name, default):
        value = getattr(args, name, None)
        return default if value is None else value

    project = project_of(args)
    root = project.root
    mission = load_mission(project.mission_file)
    as_json = bool(getattr(args, "json", False))

    def on_line(kind, line):
        if kind == "fail":
            print(f"mgrs-design check: FAIL: {line}", file=sys.stderr)
        elif kind == "error":
            print(f"mgrs-design check: error: {line}", file=sys.stderr)
        else:
            print(f"ok {line}", file=sys.stderr if as_json else sys.stdout)

    res = check_design_set(
        root, mission, LOOPS, on_line=on_line,
        rebuild=rebuild_failures if getattr(args, "rebuild", False) else None,
        certificates=bool(getattr(args, "certificates", True)),
        gamma_rtol=given("gamma_rtol", GAMMA_RTOL_DEFAULT),
        norm_cross_rtol=given("norm_rtol", NORM_CROSS_RTOL_DEFAULT),
        margin_rtol=given("margin_rtol", MARGIN_RTOL_DEFAULT),
        figure_rtol=given("figure_rtol", FIGURE_RTOL_DEFAULT))
    report = res.report
    if as_json:
        report = {**report, "status": res.status, "passed": res.status == 0}
    v = verdict(res.status == 0, failed=res.failed, file=root / "designs", summary=res.summary)
    emit("check", v, as_json=as_json, doc=report)
    return res.status
