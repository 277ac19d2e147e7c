"""``mgrs-design mc``: Monte Carlo robustness of a loop over a model of what varies.

Samples the box of the loop uniformly and seeded (``--model mission``, the default: the
``[uncertainty]`` table of ``weights/mission.toml``; ``--model paper``: the paper's Sec. 6.2 box
of the drag-free loop, omega, omega_dot and K from ``[monte_carlo]`` with everything else at its
design value, whose claim is every sample stable and ||N||inf < 1),
closes the committed, verified design around every perturbed plant and reports per sample
closed-loop stability, the certified ||N||inf, the in-band performance index, the balanced
multivariable disk margin at the plant input and the delay margin against the ``[margins]``
requirements; then a certificate over the whole box (by default the mixed-mu D-G certificate at
the specified noise levels, written as certificate.npz and checked by an independent routine
before it is claimed) and the noise margins (the factor by which each noise source may grow
before each requirement fails); with ``--search``, a bounded local worst-case search of the
box from the worst samples. Writes ``samples.csv``, ``summary.json``, ``certificate.npz`` and
``mc_<loop>.png``, one output set per loop, to ``<out>/<loop>/`` (``--out`` default
``<root>/build/mc``).

Exit status: 0 every sample meets every requirement and the certificate holds, 1 otherwise,
2 bad input. The run itself is :func:`mgrs_design.robust.run.robustness_run`.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

from mgrs_design.errors import InputError
from mgrs_design.commands._argtypes import (add_out_option, loop_choice, mc_samples, out_sets,
                                            positive_int, relative_tolerance, seed)

__all__ = ["register", "run", "DEFAULT_OUT", "LOOP_CHOICES", "MEMBERS"]

DEFAULT_OUT = Path("build") / "mc"
"""Default output directory under the project root (ignored by git)."""

LOOP_CHOICES = {"drag_free": ("drag_free",), "pitch": ("pitch",), "roll_yaw": ("roll_yaw",),
                "all": ("drag_free", "pitch", "roll_yaw")}

MEMBERS = ("samples.csv", "summary.json", "certificate.npz", "mc_*.png")
"""The files of one loop's output set (``fnmatch`` patterns; those of
:data:`mgrs_design.robust.run.OUTPUT_MEMBERS`)."""

_JOBS = positive_int(1024, "local worker processes")
_MODELS = ("mission", "paper")


def register(subparsers) -> None:
    p = subparsers.add_parser("mc", help="Monte Carlo robustness over the uncertainty model",
                              description=" ".join(__doc__.split("\n\n")[1].split()))
    p.add_argument("--loop", default="drag_free", type=loop_choice, choices=list(LOOP_CHOICES),
                   help="loop to analyse (default drag_free; drag-free is the same name)")
    p.add_argument("--model", default="mission", choices=list(_MODELS),
                   help="what varies: mission (the [uncertainty] table, default) or paper (the "
                        "Sec. 6.2 box of the drag-free loop: omega, omega_dot, K)")
    p.add_argument("--samples", type=mc_samples, default=10000,
                   help="number of samples per loop (default 10000)")
    p.add_argument("--seed", type=seed, default=0, help="seed of numpy.random.default_rng (default 0)")
    p.add_argument("--jobs", type=_JOBS, default=1, help="local worker processes (default 1)")
    p.add_argument("--executor", default="local", choices=["local", "dask"],
                   help="local processes or a Dask distributed cluster")
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address, e.g. tcp://127.0.0.1:8786 (with --executor dask)")
    add_out_option(p, "mc", layout="; one sub-folder per loop, <loop>/")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    p.add_argument("--search", action="store_true",
                   help="also run a bounded local worst-case search of the box from the worst "
                        "samples (an attained value, a lower bound of the worst case)")
    p.add_argument("--certificate", default="mixed", choices=["mixed", "complex", "none"],
                   help="certificate over the whole box: mixed (default; the mixed-mu D-G "
                        "certificate at the specified noise levels, written as certificate.npz "
                        "and verified independently), complex (the complex-mu bound) or none")
    p.add_argument("--no-certificate", action="store_const", const="none", dest="certificate",
                   help="the same as --certificate none (then only the samples decide the "
                        "exit status)")
    p.add_argument("--root", default=None, help="project folder (default: the nearest parent "
                   "of the current directory holding weights/mission.toml)")
    p.add_argument("--rtol", type=relative_tolerance, default=1e-4,
                   help="relative width of each certified ||N||inf bracket (default 1e-4)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def _check_scheduler(address: str) -> None:
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - dask is a dev dependency
        raise InputError("argument", "--executor", "dask[distributed] installed for "
                         "--executor dask", "dask") from None
    try:
        Client(address, timeout="3s", set_as_default=False).close()
    except OSError as exc:
        raise InputError("argument", "--scheduler", "a reachable Dask scheduler address",
                         f"<{address}: {exc}>") from None


def _figure_writer(args):
    """The loop figure's writer (:func:`mgrs_design.plots.robustness.loop_figure`), None
    under ``--no-figures``."""
    if args.no_figures:
        return None
    from mgrs_design.plots.robustness import loop_figure
    return loop_figure


def run(args) -> int:
    if args.executor == "dask" and not args.scheduler:
        raise InputError("argument", "--scheduler", "a Dask scheduler address with "
                         "--executor dask", None)
    if args.executor == "dask":
        _check_scheduler(args.scheduler)       # before any work: a wrong address is one line
    from mgrs_design.robust.run import OUTPUT_MEMBERS, robustness_run

    model = getattr(args, "model", "mission")
    if args.executor == "local":
        from mgrs_design.robust.executors import CHUNK_SIZE, chunk_bounds, worker_count

        jobs = worker_count(args.jobs, args.samples)
        if jobs < args.jobs:
            chunks = len(chunk_bounds(args.samples))
            print(f"mgrs-design mc: note: --jobs {args.jobs} capped to {jobs} worker"
                  f"{'s' if jobs > 1 else ''} ({args.samples} samples are {chunks} chunk"
                  f"{'s' if chunks > 1 else ''} of at most {CHUNK_SIZE}; {os.cpu_count()} "
                  "CPUs)", file=sys.stderr)
            args.jobs = jobs
    sets: dict = {}

    def out(root, loops):                       # checked before any work: one line
        sets.update(out_sets(args, root, "mc", loops, owns=OUTPUT_MEMBERS)[1])
        return sets

    def on_loop(result, folder):
        if not args.json:
            _print_text(result.summary, folder)

    loop = "all" if args.loop == "all" else args.loop
    res = robustness_run(args.root, loop, model=model, samples=args.samples, seed=args.seed,
                         jobs=args.jobs, executor=args.executor, scheduler=args.scheduler,
                         search=args.search, certificate=args.certificate,
                         rtol=args.rtol, out=out, figures=_figure_writer(args),
                         progress=None if args.json else _stage, on_loop=on_loop)
    from mgrs_design.commands._verdict import emit, verdict

    loops = list(res.loops)
    rv = res.verdict
    v = verdict(rv.passed, failed=rv.failed, summary=rv.summary, note=rv.note,
                file=sets[loops[0]] / "summary.json" if len(loops) == 1 else _common(sets))
    doc = (res.loops[loops[0]].summary if len(loops) == 1
           else {"loops": {k: r.summary for k, r in res.loops.items()}})
    return emit(f"mc {loops[0]}" if len(loops) == 1 else "mc", v, as_json=args.json, doc=doc)


def _stage(msg: str) -> None:
    """One line per stage on stdout when it is not a terminal (logs), nothing otherwise and
    nothing with ``--json`` (stdout is then the JSON document; stderr stays for the one-line
    error)."""
    if not sys.stdout.isatty():
        print(f"mc: {msg}", flush=True)


def _common(sets) -> Path:
    """The folder holding every loop's set (``OUT``)."""
    return Path(os.path.commonpath([str(p) for p in sets.values()]))


def _fmt(x) -> str:
    return "n/a" if x is None else (f"{x:.6g}" if isinstance(x, float) and math.isfinite(x)
                                    else str(x))


def _print_text(s: dict, out: Path) -> None:
    q, wc, m = s["quantiles"], s["worst_case"], s["margins"]
    loop = s["loop"]
    r = s["requirements"]
    claim = f" ({s['claim']})" if s.get("claim") else ""
    print(f"mc {loop}: {s['samples']} samples, seed {s['seed']}: {s['stable']} stable; "
          f"{s['requirements_met']:.4f} meet every requirement{claim}")
    disk = ("not required" if r["disk_alpha_min"] is None
            else f">= {r['disk_alpha_min']}")
    delay = ("not required" if r["delay_margin_min_s"] is None
             else f">= {r['delay_margin_min_s']:.4g} s")
    print(f"mc {loop}: certified ||N||inf max {_fmt(s['max_hinf'])}, p50 {_fmt(q['p50'])}, "
          f"p95 {_fmt(q['p95'])}, p99 {_fmt(q['p99'])} (nominal {s['design_gamma']:.6g}); "
          f"min disk alpha {_fmt(m['min_disk_alpha'])} ({disk}),"
          f" min delay margin {_fmt(m['min_delay_margin_s'])} s ({delay})")
    params = ", ".join(f"{k} {v:.4g}" for k, v in wc["parameters"].items())
    print(f"mc {loop}: worst sample #{wc['index']}: ||N||inf {_fmt(wc['hinf'])} at {params}")
    ws = s.get("worst_case_search")
    if ws is not None:
        params = ", ".join(f"{k} {v:.4g}" for k, v in ws["parameters"].items())
        print(f"mc {loop}: worst-case search ({ws['evaluations']} evaluations from samples "
              f"{ws['start_indices']}): ||N||inf {_fmt(ws['hinf'])} (stable {ws['stable']}) at "
              f"{params}")
    c = s["certificate"]
    if c is not None and "peak_mu_rp_lower" in c:
        print(f"mc {loop}: certificate (mixed mu, noise at specification): robust stability "
              f"{c['robust_stability']} (peak mu_RS {_fmt(c['peak_mu_rs'])}, max box scale "
              f"{_fmt(c['max_box_scale_rs'])}), robust performance {c['robust_performance']} "
              f"(peak mu_RP {_fmt(c['peak_mu_rp'])}, lower {_fmt(c['peak_mu_rp_lower'])}, max "
              f"box scale {_fmt(c['max_box_scale_rp'])}); file verified {c['verified']}: "
              f"{c['file']}")
        lim = c.get("limiting_parameters") or []
        if lim:
            print(f"mc {loop}: peak mu_RP with one parameter held at its centre (most limiting "
                  "first): " + ", ".join(f"{p['parameter']} {p['peak_mu_rp_without']:.4g}"
                                         for p in lim[:5]))
    elif c is not None:
        print(f"mc {loop}: certificate ({c['method']}): robust stability {c['robust_stability']}"
              f" (peak mu {_fmt(c['peak_mu_rs'])}, max box scale {_fmt(c['max_box_scale'])}), "
              f"robust performance {c['robust_performance']} (peak mu {_fmt(c['peak_mu_rp'])}); "
              f"certified performance level over the box ||N||inf < {_fmt(c.get('robust_gain'))}")
    nm, met = s.get("noise_margins"), s.get("noise_ranges_met", {})
    for src, per in (nm or {}).items():
        m = met.get(src, {})
        vs = "no range" if m.get("met") is None else (
            f"range up to {m['range_upper']:g} {'met' if m['met'] else 'NOT met'}")
        print(f"mc {loop}: noise margin {src}: "
              + ", ".join(f"{r} x{_fmt(k) if k is not None else ' unbounded'}"
                          for r, k in per.items()) + f" ({vs})")
    print(f"mc {loop}: wrote {out}")
    sys.stdout.flush()
