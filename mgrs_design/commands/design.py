"""``mgrs-design design {drag-free,pitch,roll-yaw,all} [--root DIR] [--dry-run]``.

Synthesizes the H-infinity controllers (Sec. 6.2, 6.3), prints gamma and the loop metrics, and
writes ``designs/<loop>.json`` (schema ``mgrs-design/controller/v1``) and ``designs/<loop>.h``.
All or nothing: every input file is checked and every design made and validated before the first
file is written, so a malformed weight file stops the command (one line naming file, table and
key; exit 2) and leaves the existing designs untouched. A design that fails its certification
(unstable, or the recomputed norm disagrees with the engine) is also not written (exit 1), and
neither is a set that fails ``check``'s gate (||N||inf >= 1, an unstable discrete loop, ...):
exit 1, the previous set kept, unless ``--force`` asks for it to be written anyway. The set is
committed atomically (:func:`mgrs_design.artifact.outputset.commit_set`).
"""

from __future__ import annotations

import sys

from ..errors import AssumptionError, CertificationError, ConvergenceError

__all__ = ["register", "run", "LOOP_CHOICES", "format_summary"]

LOOP_CHOICES = {"drag-free": ("drag_free",), "pitch": ("pitch",), "roll-yaw": ("roll_yaw",),
                "all": ("drag_free", "pitch", "roll_yaw")}
"""Command-line loop name -> loops designed."""

_SHOWN = ("s_bandwidth_hz", "t_bandwidth_hz", "lower_bound_hz", "rate_norm",
          "max_inverse_wp_in_band", "discrete_gamma", "discrete_stable", "peak_s", "peak_t",
          "in_band_index", "in_band_implied_asd", "out_of_band_peak_row", "margin_gain_db",
          "margin_phase_deg", "margin_delay_s", "margin_disk_input_alpha")


def register(subparsers) -> None:
    p = subparsers.add_parser("design", help="synthesize the H-infinity controllers and write "
                              "designs/*.json and designs/*.h",
                              description=__doc__.split("\n\n")[1])
    p.add_argument("loop", choices=tuple(LOOP_CHOICES), help="loop to design, or all")
    p.add_argument("--root", default=".", help="repository root holding weights/ and designs/ "
                   "(default: the current directory)")
    p.add_argument("--dry-run", action="store_true",
                   help="synthesize and validate, write nothing")
    p.add_argument("--force", action="store_true",
                   help="write the designs even when they fail check's gate (||N||inf >= 1, "
                        "unstable discrete loop); check will then fail")
    p.set_defaults(func=run)


def _fmt(v) -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def format_summary(doc: dict) -> str:
    """One line per loop: gamma, peak frequency and the main metrics."""
    m = doc["metrics"]
    parts = [f"{doc['loop']}: gamma = {doc['gamma']:.4f} at {doc['peak_frequency_hz']:.4g} Hz"]
    parts += [f"{k} = {_fmt(m[k])}" for k in _SHOWN if k in m and m[k] is not None]
    return ", ".join(parts)


def _gate(made, root) -> list[str]:
    """``check``'s gate on the documents about to be written (same function as ``check``)."""
    import json
    from pathlib import Path

    from ..artifact.io import Design
    from ..design import DESIGNS_DIR, design_set_files
    from ..certify import design_failures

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


def run(args) -> int:
    from ..design import design_loops, write_design_set

    loops = LOOP_CHOICES[args.loop]
    progress = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        def progress(items):
            return tqdm(items, desc="design", unit="loop", file=sys.stderr)
    try:
        made = design_loops(loops, args.root, write=False, progress=progress)
    except AssumptionError as exc:  # the weights violate an H-infinity assumption
        print(f"mgrs-design design: error: {exc}; nothing was written", file=sys.stderr)
        return 2
    except (CertificationError, ConvergenceError) as exc:
        print(f"mgrs-design design: failed: {exc}; nothing was written", file=sys.stderr)
        return 1
    fails = _gate(made, args.root)
    for _, doc, _ in made:
        print(format_summary(doc))
    if fails:
        for line in fails:
            print(f"mgrs-design design: FAIL: {line}", file=sys.stderr)
        if not getattr(args, "force", False):
            if not args.dry_run:
                print("mgrs-design design: failed check's gate; nothing was written (the "
                      "previous designs are kept; --force writes them anyway)", file=sys.stderr)
            return 1
    if args.dry_run:
        return 1 if fails else 0
    paths = write_design_set([doc for _, doc, _ in made], args.root)
    for jpath, hpath in paths:
        print(f"  wrote {jpath} and {hpath}")
    return 1 if fails else 0
