"""``mgrs-design certify {drag_free,pitch,roll_yaw,all} [--root DIR] [--json]``.

Makes each committed design's mixed-mu certificate, ``designs/<loop>.certificate.npz``: the
design's exported controller over the loop's mission box (the ``[uncertainty]`` table, every
noise scale at the specification), by the maker ``mgrs-design mc`` uses, checked by the
independent verifier before it is written, and bound to its design by the sha256 of
``designs/<loop>.json`` (:func:`mgrs_design.robust.design_certificate.certify_designs`). The
certificates join the design set in one atomic commit (the other members carried unchanged,
``SHA256SUMS`` rewritten whole); a certificate with the bytes already committed is kept. ``make
designs`` runs it after ``design all``; ``check`` re-verifies every certificate.

Exit status: 0 every certificate shows robust performance over its box, 1 one does not (the
file is written all the same: it is what ``check`` reports), 2 a missing, stale or tampered
design set (run ``mgrs-design design all`` first).
"""

from __future__ import annotations

import sys

__all__ = ["register", "run"]


def register(subparsers) -> None:
    from mgrs_design.commands._argtypes import add_root_option, loop_choice
    from mgrs_design.commands.design import LOOP_CHOICES

    p = subparsers.add_parser("certify", help="write each design's mixed-mu certificate "
                              "(designs/<loop>.certificate.npz)",
                              description=__doc__.split("\n\n")[1])
    p.add_argument("loop", type=loop_choice, choices=tuple(LOOP_CHOICES),
                   help="loop to certify, or all (drag-free and drag_free are one name)")
    add_root_option(p)
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (loop -> the certificate's figures) instead of "
                        "the summary lines; progress stays on stderr")
    p.set_defaults(func=run)


def run(args) -> int:
    import json

    from mgrs_design.commands._argtypes import project_of
    from mgrs_design.commands._progress import Progress
    from mgrs_design.commands._verdict import emit, verdict
    from mgrs_design.commands.design import LOOP_CHOICES
    from mgrs_design.robust.design_certificate import certify_designs

    root = project_of(args).root
    loops = LOOP_CHOICES[args.loop]
    as_json = bool(getattr(args, "json", False))
    with Progress("certify", total=len(loops), unit="loop") as prog:
        results = certify_designs(root, loops, progress=prog.stage)
    for r in results:
        print(f"{r.line} ({r.seconds:.1f} s)", file=sys.stderr if as_json else sys.stdout)
    bad = [r for r in results if not r.summary["robust_performance"]]
    failed = [f"{r.loop}: robust performance not certified (verified mu_RP bound "
              f"{_num(r.summary.get('verified_level'))})" for r in bad]
    summary = ", ".join(f"{r.loop} mu_RP <= {_num(r.summary.get('verified_level'))}"
                        for r in results) + "; robust performance certified on every loop"
    v = verdict(not bad, failed=failed, summary=summary, file=root / "designs")
    return emit("certify", v, as_json=as_json,
                doc={r.loop: r.summary for r in results} if as_json else None)


def _num(x) -> str:
    return "n/a" if x is None else f"{x:.4g}"
