"""``mgrs-design design {drag-free,pitch,roll-yaw,all} [--root DIR] [--dry-run] [--json]``.

Synthesizes the controllers (H-infinity, Sec. 6.2, 6.3, or mu-synthesis by D-K iteration when
the weight file's ``[synthesis] method`` is ``"dk"``), prints gamma and the loop metrics, and
writes ``designs/<loop>.json`` (schema ``mgrs-design/controller/v1``) and ``designs/<loop>.h``.
All or nothing: every input file is checked and every design made and validated before the first
file is written, so a malformed weight file stops the command (one line naming file, table and
key; exit 2) and leaves the existing designs untouched. A design that fails its certification
(unstable, or the recomputed norm disagrees with the engine) is also not written (exit 1), and
neither is a set that fails ``check``'s gate (||N||inf >= 1, an unstable discrete loop, ...):
exit 1, the previous set kept, unless ``--force`` asks for it to be written anyway. The set is
committed atomically (:func:`mgrs_design.artifact.outputset.commit_set`). A loop whose
committed files were made from the same inputs and are equivalent to the new design (the same
systems and figures to their tolerances, as another CPU makes them:
:mod:`mgrs_design.certification.equivalence`) keeps its files byte for byte; each loop's line says whether it
was kept or written, and why.
"""

from __future__ import annotations

import math
import sys

from mgrs_design.errors import AssumptionError, CertificationError, ConvergenceError

__all__ = ["register", "run", "LOOP_CHOICES", "format_summary"]

LOOP_CHOICES = {"drag_free": ("drag_free",), "pitch": ("pitch",), "roll_yaw": ("roll_yaw",),
                "all": ("drag_free", "pitch", "roll_yaw")}
"""Command-line loop name -> loops designed."""

def register(subparsers) -> None:
    from mgrs_design.commands._argtypes import add_root_option, loop_choice

    p = subparsers.add_parser("design", help="synthesize the H-infinity controllers and write "
                              "designs/*.json and designs/*.h",
                              description=__doc__.split("\n\n")[1])
    p.add_argument("loop", type=loop_choice, choices=tuple(LOOP_CHOICES),
                   help="loop to design, or all (drag-free and drag_free are one name)")
    add_root_option(p)
    p.add_argument("--dry-run", action="store_true",
                   help="synthesize and validate, write nothing")
    p.add_argument("--force", action="store_true",
                   help="write the designs even when they fail check's gate (||N||inf >= 1, "
                        "unstable discrete loop); check will then fail")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (loop -> gamma and metrics) instead of the "
                        "summary lines; progress stays on stderr")
    p.set_defaults(func=run)


_PREFIXES = ((1.0, ""), (1e-3, "m"), (1e-6, "u"), (1e-9, "n"))


def format_hz(f) -> str:
    """A frequency with an SI prefix and 3 significant digits (``5.13 mHz``); ``-`` if None."""
    if f is None:
        return "-"
    f = float(f)
    if f == 0 or not math.isfinite(f):
        return f"{f:g} Hz"
    for scale, prefix in _PREFIXES:
        if abs(f) >= scale:
            return f"{f / scale:.3g} {prefix}Hz"
    return f"{f / 1e-9:.3g} nHz"


def _num(v, digits: int = 3) -> str:
    return "-" if v is None else f"{float(v):.{digits}g}"


def format_summary(doc: dict) -> str:
    """One line per loop: gamma (4 decimals) and its peak frequency, bandwidths, margins and the
    in-band figures, each with its unit and 3 significant digits."""
    m = doc["metrics"]
    loop = doc["loop"]
    parts = [f"{loop}: gamma = {doc['gamma']:.4f} at {format_hz(doc['peak_frequency_hz'])}"]

    def add(label, key, fmt):
        if m.get(key) is not None:
            parts.append(f"{label} {fmt(m[key])}")

    add("S bandwidth", "s_bandwidth_hz", format_hz)
    add("T bandwidth", "t_bandwidth_hz", format_hz)
    add("lower bound", "lower_bound_hz", format_hz)
    add("||N_rate||inf", "rate_norm", lambda v: f"{_num(v)} rad/s/rtHz")
    add("peak |S|", "peak_s", _num)
    add("peak |T|", "peak_t", _num)
    add("gain margin", "margin_gain_db", lambda v: f"{float(v):.1f} dB")
    add("phase margin", "margin_phase_deg", lambda v: f"{float(v):.1f} deg")
    add("delay margin", "margin_delay_s", lambda v: f"{_num(v)} s")
    add("disk alpha", "margin_disk_input_alpha", lambda v: f"{float(v):.2f}")
    add("discrete gamma", "discrete_gamma", lambda v: f"{float(v):.4f}")
    if m.get("discrete_stable") is not None:
        parts.append("discrete loop " + ("stable" if m["discrete_stable"] else "UNSTABLE"))
    add("in-band index", "in_band_index", _num)
    unit = "m/rtHz" if loop == "drag_free" else "rad/rtHz"
    add("implied ASD in band", "in_band_implied_asd", lambda v: f"{_num(v, 2)} {unit}")
    dk = m.get("mu_synthesis")
    if dk:
        mus = " -> ".join(f"{it['peak_mu']:.4g}" for it in dk["iterations"])
        state = ("converged" if dk["converged"] else f"NOT converged ({dk['stop_reason']})")
        parts.append(f"D-K peak mu (complex bound) per iteration {mus}, best iteration "
                     f"{dk['best_iteration']}, exported controller {dk['exported_peak_mu']:.4g}"
                     f", {state}")
    return ", ".join(parts)


def summary_json(made) -> str:
    """``--json``: ``{loop: {"gamma", "peak_frequency_hz", "metrics"}}`` (numbers unrounded)."""
    import json

    return json.dumps({doc["loop"]: {"gamma": doc["gamma"],
                                     "peak_frequency_hz": doc["peak_frequency_hz"],
                                     "metrics": doc["metrics"]} for _, doc, _ in made},
                      indent=2, sort_keys=True)


def run(args) -> int:
    from mgrs_design.robust.dk_design import design_loops
    from mgrs_design.synthesis.design import gate_failures, write_design_set
    from mgrs_design.commands._argtypes import project_of
    from mgrs_design.commands._progress import Progress

    root = project_of(args).root
    loops = LOOP_CHOICES[args.loop]
    with Progress("design", total=len(loops), unit="loop") as prog:
        def progress(inputs):
            return prog.iterate(inputs, name=lambda inp: f"synthesize {inp.loop}")
        try:
            made = design_loops(loops, root, write=False, progress=progress)
        except AssumptionError as exc:  # the weights violate an H-infinity assumption
            print(f"mgrs-design design: error: {exc}; nothing was written", file=sys.stderr)
            return 2
        except (CertificationError, ConvergenceError) as exc:
            from mgrs_design.commands._verdict import emit, verdict

            print(f"mgrs-design design: failed: {exc}; nothing was written", file=sys.stderr)
            return emit("design", verdict(False, failed=[f"synthesis ({type(exc).__name__})"],
                                          file=root / "designs"),
                        as_json=bool(getattr(args, "json", False)), doc={})
        prog.stage("check's gate", advance=False)
        fails = gate_failures(made, root)
    import json

    from mgrs_design.commands._verdict import emit, verdict

    as_json = bool(getattr(args, "json", False))
    if not as_json:
        for _, doc, _ in made:
            print(format_summary(doc))
    ddir = root / "designs"
    gammas = ", ".join(f"{doc['loop']} gamma {doc['gamma']:.4g}" for _, doc, _ in made)

    def finish(what: str) -> int:
        v = verdict(not fails, failed=[f"check's gate: {line}" for line in fails],
                    summary=f"{gammas}; every design passes check's gate{what}", file=ddir)
        return emit("design", v, as_json=as_json, doc=json.loads(summary_json(made)))
    if fails:
        for line in fails:
            print(f"mgrs-design design: FAIL: {line}", file=sys.stderr)
        if not getattr(args, "force", False):
            if not args.dry_run:
                print("mgrs-design design: failed check's gate; nothing was written (the "
                      "previous designs are kept; --force writes them anyway)", file=sys.stderr)
            return finish("")
    if args.dry_run:
        return finish(" (dry run: nothing written)")
    writes = write_design_set([doc for _, doc, _ in made], root)
    for w in writes:        # on stderr with --json: stdout is the one JSON object
        print(f"  {'wrote' if w.written else 'kept'} {w.json_path} and {w.header_path}: "
              f"{w.reason}", file=sys.stderr if as_json else sys.stdout)
        cert = ddir / f"{w.loop}.certificate.npz"
        if w.written and cert.is_file():     # carried: it certifies the design replaced
            print(f"  {cert} certifies the previous design: run mgrs-design certify "
                  f"{w.loop}", file=sys.stderr if as_json else sys.stdout)
    return finish("")
