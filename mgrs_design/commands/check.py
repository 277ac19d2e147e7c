"""``mgrs-design check [--root DIR] [--rebuild]``: the ||N||inf < 1 gate over the design set.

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
  delay, :func:`mgrs_design.discretize.controller_discrete`) and require every matrix to agree
  within ``DISCRETE_RTOL_DEFAULT`` times the largest entry of the recomputed ``[A B; C D]``;
* close the discrete loop (:func:`mgrs_design.certify.verify_discrete_loop`): it must be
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
  recomputation within ``MARGIN_RTOL_DEFAULT``.

The certification itself is :mod:`mgrs_design.certify` (:func:`~mgrs_design.certify.check_design`,
the same gate ``design`` runs before it writes); this module is its command line.

``--rebuild`` also re-synthesizes every loop in memory from the current input files and
requires the files (JSON, header, manifest) to be byte-identical to the result.

The project folder is ``--root`` or else the nearest parent of the current directory holding
``weights/mission.toml`` (:func:`mgrs_design.project.find_root`).

Exit status: 0 all pass, 1 a check failed, 2 a design file is corrupt (unreadable or invalid).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..errors import ArtifactError
from ._argtypes import relative_tolerance

__all__ = ["register", "run", "check_design", "design_failures", "GAMMA_RTOL_DEFAULT",
           "DISCRETE_RTOL_DEFAULT", "NORM_CROSS_RTOL_DEFAULT", "MARGIN_RTOL_DEFAULT"]

_FROM_CERTIFY = ("check_design", "design_failures", "GAMMA_RTOL_DEFAULT",
                 "DISCRETE_RTOL_DEFAULT", "NORM_CROSS_RTOL_DEFAULT", "MARGIN_RTOL_DEFAULT")


def __getattr__(name):
    # the certification (numpy, scipy, python-control) is imported only when used, so that
    # the CLI starts fast and a Ctrl-C during start-up is one line
    if name in _FROM_CERTIFY:
        from .. import certify
        return getattr(certify, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def register(subparsers) -> None:
    p = subparsers.add_parser("check", help="re-verify every designs/*.json (the ||N||inf < 1 "
                              "and margins gate)", description="Re-verify the design set: every "
                              "declared loop present, content digests, closed-loop stability and "
                              "||N||inf < 1 recomputed from the file (and by SLICOT AB13DD), the "
                              "stored gamma, input-file staleness, the discretization, the "
                              "discrete loop, the C header and every stability margin against "
                              "the mission's [margins]. Exit 0 all pass, 1 a check failed, 2 a "
                              "design file is corrupt.")
    p.add_argument("--root", default=None, metavar="DIR",
                   help="project folder holding weights/ and designs/ (default: the nearest "
                        "parent of the current directory holding weights/mission.toml)")
    p.add_argument("--gamma-rtol", type=relative_tolerance, default=None,
                   help="relative agreement of stored and recomputed norms (default "
                        "mgrs_design.certify.GAMMA_RTOL_DEFAULT, 1e-7)")
    p.add_argument("--norm-rtol", type=relative_tolerance, default=None,
                   help="relative agreement of the engine's norm and the second method's "
                        "(SLICOT AB13DD / sweep; default "
                        "mgrs_design.certify.NORM_CROSS_RTOL_DEFAULT, 1e-6)")
    p.add_argument("--margin-rtol", type=relative_tolerance, default=None,
                   help="relative agreement of stored and recomputed margins (default "
                        "mgrs_design.certify.MARGIN_RTOL_DEFAULT, 1e-6)")
    p.add_argument("--rebuild", action="store_true",
                   help="also re-synthesize every loop in memory and compare bytes with the files")
    p.set_defaults(func=run)


def _rebuild_failures(root: Path, loops) -> list[str]:
    from ..artifact.outputset import MANIFEST_NAME, manifest_text
    from ..design import DESIGNS_DIR, design_loops, design_set_files

    made = design_loops(loops, root, write=False)
    files = design_set_files([doc for _, doc, _ in made])
    want = {n: t.encode("utf-8") for n, t in files.items()}
    want[MANIFEST_NAME] = manifest_text(want).encode("utf-8")
    fails = []
    for name, text in want.items():
        path = root / DESIGNS_DIR / name
        try:
            got = path.read_bytes()
        except OSError:
            got = None
        if got != text:
            hint = ("" if got is None or os.environ.get("OPENBLAS_CORETYPE") else
                    " (the last digits depend on the CPU's BLAS kernels: the committed set is "
                    "made with OPENBLAS_CORETYPE=Haswell, as `make` sets it)")
            fails.append(f"{path}: rebuild: expected the bytes re-synthesized from the current "
                         f"inputs, found {'no file' if got is None else 'different bytes'}; "
                         f"run mgrs-design design all{hint}")
    return fails


def run(args) -> int:
    """Check ``designs/`` holding its lock shared (``artifact.setlock``): a ``design`` run
    committing meanwhile waits, so every file checked belongs to one set and a set being
    replaced is never reported as tampered with."""
    from ..artifact.outputset import reading
    from ..design import DESIGNS_DIR
    from ..project import find_root

    with reading(find_root(args.root) / DESIGNS_DIR):
        return _run(args)


def _run(args) -> int:
    from ..artifact.io import LOOPS
    from ..artifact.outputset import MANIFEST_NAME, load_manifest
    from ..design import DESIGNS_DIR, MISSION_FILE
    from ..certify import (GAMMA_RTOL_DEFAULT, MARGIN_RTOL_DEFAULT, NORM_CROSS_RTOL_DEFAULT,
                           check_design)
    from ..mission import load_mission
    from ..project import find_root

    def given(name, default):
        value = getattr(args, name, None)
        return default if value is None else value

    root = find_root(args.root)
    mission = load_mission(root / MISSION_FILE)
    ddir = root / DESIGNS_DIR

    def fail(line):
        print(f"mgrs-design check: FAIL: {line}", file=sys.stderr)

    if not any((ddir / f"{loop}.json").exists() for loop in LOOPS):
        fail(f"no designs in {ddir}; run mgrs-design design all")
        return 1
    status = 0
    manifest = None
    try:
        manifest = load_manifest(ddir)["files"]
    except ArtifactError as exc:
        fail(f"content digest: {exc}")
        status = 1
    for loop in LOOPS:
        path = ddir / f"{loop}.json"
        if not path.exists() and not path.is_symlink():
            fail(f"{path}: missing: every declared loop ({', '.join(LOOPS)}) needs its design; "
                 "run mgrs-design design all")
            status = max(status, 1)
            continue
        try:
            fails, summary = check_design(
                path, root, mission, gamma_rtol=given("gamma_rtol", GAMMA_RTOL_DEFAULT),
                manifest=manifest,
                norm_cross_rtol=given("norm_rtol", NORM_CROSS_RTOL_DEFAULT),
                margin_rtol=given("margin_rtol", MARGIN_RTOL_DEFAULT))
        except ArtifactError as exc:
            print(f"mgrs-design check: error: {exc}", file=sys.stderr)
            status = 2
            continue
        if fails:
            for line in fails:
                fail(line)
            status = max(status, 1)
        else:
            print(f"ok {summary}")
    if getattr(args, "rebuild", False):
        fails = _rebuild_failures(root, LOOPS)
        for line in fails:
            fail(line)
        if fails:
            status = max(status, 1)
        else:
            print(f"ok rebuild: {ddir} (every loop's JSON, header and {MANIFEST_NAME}) is "
                  "byte-identical to a fresh synthesis")
    return status
