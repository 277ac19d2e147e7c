"""``mgrs-design mc``: Monte Carlo robustness of the drag-free loop (Sec. 6.2), batched.

Samples omega = omega_bar + delta, omega_dot and diag K uniformly in the mission file's
``[monte_carlo]`` box, closes the nominal design ``designs/drag_free.json`` around every
perturbed plant of eq. (21) and certifies stability and ||N||inf (eq. 23) for each sample.
Writes ``<out>/samples.csv`` (one row per sample) and ``<out>/summary.json``, and the figures
``mc_histogram.png`` and ``mc_scatter.png`` in ``--figures``. ``--search`` adds the worst-case
search (corners, then bounded local optimization), ``--lmi`` the common-quadratic-Lyapunov
certificate attempt with bisection on the box fraction.

Exit status: 0 every sample stable with ||N||inf < 1, 1 otherwise, 2 bad input.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import InputError
from ._argtypes import mc_samples, positive_int, relative_tolerance, seed

__all__ = ["register", "run", "DEFAULT_OUT"]

DEFAULT_OUT = Path("designs") / "mc"
"""Default output directory (ignored by git)."""


_JOBS = positive_int(1024, "local worker processes")


def register(subparsers) -> None:
    p = subparsers.add_parser("mc", help="Monte Carlo robustness of the drag-free loop "
                              "(Sec. 6.2)", description=" ".join(__doc__.split("\n\n")[1].split()))
    p.add_argument("--loop", default="drag-free", choices=["drag-free"],
                   help="loop to analyse (only the drag-free plant has uncertain parameters)")
    p.add_argument("--samples", type=mc_samples, default=10000,
                   help="number of samples (default 10000; at most 2**21, a memory bound)")
    p.add_argument("--seed", type=seed, default=0, help="seed of numpy.random.default_rng (default 0)")
    p.add_argument("--jobs", type=_JOBS, default=1, help="local worker processes (default 1)")
    p.add_argument("--executor", default="local", choices=["local", "dask"],
                   help="local processes or a Dask distributed cluster")
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address, e.g. tcp://127.0.0.1:8786 (with --executor dask)")
    p.add_argument("--out", default=None, help=f"output directory (default {DEFAULT_OUT})")
    p.add_argument("--figures", default=None,
                   help="figure directory (default docs/figures under --root)")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    p.add_argument("--root", default=".", help="repository root holding weights/ and designs/ (default: the current "
                        "directory)")
    p.add_argument("--mission", default=None,
                   help="mission file (default weights/mission.toml under --root)")
    p.add_argument("--rtol", type=relative_tolerance, default=1e-4,
                   help="relative width of each certified bracket (default 1e-4)")
    p.add_argument("--search", action="store_true", help="also run the worst-case search")
    p.add_argument("--lmi", action="store_true",
                   help="also attempt the common quadratic Lyapunov certificate")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def _int_arg(text, name, minimum):
    try:
        value = int(str(text))
    except ValueError:
        raise InputError("argument", name, "an integer", text) from None
    if value < minimum:
        what = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        raise InputError("argument", name, what, value)
    return value


def _float_arg(text, name):
    try:
        value = float(str(text))
    except ValueError:
        raise InputError("argument", name, "a number", text) from None
    if not (value > 0 and value < 1):
        raise InputError("argument", name, "a relative tolerance in (0, 1)", value)
    return value


def run(args) -> int:
    samples_n = _int_arg(args.samples, "--samples", 1)
    seed = _int_arg(args.seed, "--seed", 0)
    jobs = _int_arg(args.jobs, "--jobs", 1)
    rtol = _float_arg(args.rtol, "--rtol")
    if args.executor == "dask" and not args.scheduler:
        raise InputError("argument", "--scheduler", "a Dask scheduler address with "
                         "--executor dask", None)

    from ..artifact.designset import load_design_set
    from ..artifact.io import canonical_json
    from ..artifact.outputset import commit_set
    from ..mission import load_mission
    from ..robust.executors import run_chunks, single_thread_blas
    from ..robust import (box_from_mission, draw_samples, family_from_design, results_csv,
                          summarize)
    from ..shaping import load_weights
    from ..thrusters import configuration_matrix, load_geometry, row_l1_norms

    root = Path(args.root)
    mission_path = Path(args.mission) if args.mission else root / "weights" / "mission.toml"
    mission = load_mission(mission_path)
    box = box_from_mission(mission)          # refuses inverted ranges (InputError)
    row_norms = row_l1_norms(configuration_matrix(load_geometry(root / "weights" /
                                                                "thrusters.toml")))
    weights = load_weights(root / "weights" / "drag_free.toml", mission, row_norms,
                           loop="drag_free")
    # the same verification as simulate: manifest, content digests, staleness, sampling, header
    design = load_design_set(root / "designs", mission, root, loops=("drag_free",))["drag_free"]
    family = family_from_design(design, mission, weights)
    samples = draw_samples(box, samples_n, seed)
    results = run_chunks(family, samples, executor=args.executor, jobs=jobs,
                         scheduler=args.scheduler, options={"rtol": rtol})
    summary = {"loop": "drag_free", "design_gamma": float(design.gamma),
               "design_inputs_sha256": design.inputs_sha256}
    summary.update(summarize(samples, results, seed=seed, box=box, rtol=rtol))
    if args.search or args.lmi:
        with single_thread_blas():
            if args.search:
                from ..robust.worstcase import worst_case_search

                summary["search"] = worst_case_search(family, box, samples=samples,
                                                      sample_hinf=results.hinf,
                                                      rtol=rtol).as_dict()
            if args.lmi:
                from ..robust.lmi import certify_fraction

                summary["lmi"] = certify_fraction(family, box).as_dict()
    out = Path(args.out) if args.out else root / DEFAULT_OUT
    commit_set(out, {"samples.csv": results_csv(samples, results),   # one set: both or none
                     "summary.json": canonical_json(summary)})
    if not args.no_figures:
        from ..robust.plots import histogram_figure, scatter_figure

        figs = Path(args.figures) if args.figures else root / "docs" / "figures"
        title = f"drag-free Monte Carlo: {samples_n} samples, seed {seed}"
        histogram_figure(figs / "mc_histogram.png", results.hinf, lower=results.hinf_lower,
                         nominal=design.gamma, title=title)
        scatter_figure(figs / "mc_scatter.png", samples.theta, results.hinf,
                       mission.omega_bar, title=title)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        _print_text(summary, out)
    return 0 if summary["passed"] else 1


def _print_text(s: dict, out: Path) -> None:
    q = s["quantiles"]
    wc = s["worst_case"]
    print(f"mc: {s['samples']} samples, seed {s['seed']}: {s['stable']} stable, "
          f"{s['above_bound']} with ||N||inf >= 1 or unstable")
    print(f"mc: certified ||N||inf max {s['max_hinf']}, p50 {q['p50']}, p95 {q['p95']}, "
          f"p99 {q['p99']} (nominal {s['design_gamma']:.6g})")
    print(f"mc: worst sample #{wc['index']}: omega {wc['omega']}, omega_dot {wc['omega_dot']}, "
          f"K {wc['stiffness']}, ||N||inf {wc['hinf']}, margin {wc['margin']}")
    if "search" in s:
        r = s["search"]
        print(f"mc: worst-case search: ||N||inf {r['hinf']} at omega {r['omega']}, omega_dot "
              f"{r['omega_dot']}, K {r['stiffness']}; margin {r['margin']}")
    if "lmi" in s:
        r = s["lmi"]
        print(f"mc: time-varying stability certificate: {r['verdict']}")
    print(f"mc: wrote {out / 'samples.csv'} and {out / 'summary.json'}")
    sys.stdout.flush()
