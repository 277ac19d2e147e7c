"""Benchmark of a loop's D-K design (``[synthesis] method = "dk"``) beside dkpy.

Run: ``.venv/bin/python benchmarks/bench_dk_loop.py [--loop roll_yaw] [--root DIR]
[--iterations N] [--order K] [--points P] [--no-dkpy]``

The problem is the loop's generalized plant over its ``[uncertainty]`` box with the
repetitions of the small M-Delta model
(:func:`mgrs_design.robust.dk_plant.uncertain_generalized_plant`, ``reduce=True``), the
structure one complex scalar per Delta channel and the performance block one full complex
block (dkpy 0.1.9 supports complex blocks only: ``RealDiagonalBlock`` raises
``NotImplementedError``), on one common grid of ``--points`` frequencies (log-spaced over the
plant's dynamics). Three runs, each with ``--iterations`` K steps after the first and every
scaling fitted at ``--order``:

* ours from the loop's H-infinity design (iteration 0 is its analysis: what ``mgrs-design
  design`` does);
* ours from the unscaled H-infinity design of the uncertain plant (the start dkpy makes);
* dkpy (``HinfSynSlicot``, ``SsvLmiBisection`` single-process, ``DScaleFitSlicot``, as its
  README's example), when importable.

For each it prints the mu it reports per iteration, the peak complex-mu bound of its final
controller re-evaluated by one common routine on a grid twice as dense, the controller's
order and the design loop's ``||F_l(P, K)||inf`` (certified, our norm), and the wall time, also
as a ratio to an anchor computation run in the same process (the real Schur form of a fixed
seeded 120 x 120 matrix); with ``--mixed``, also the mixed-mu robust-performance bound of
each final controller (``mixed_mu_certificate``, the certificate of ``mc``, noise scales at
their specification). Then the full design of ``synthesize_dk`` with the weight file's own
``[synthesis]`` bounds and default grid is timed (``--design``). ``--prescale`` scales the
Delta channels by the constant diagonal scalings of the complex bound at the H-infinity
design's peak first (the same mu for every controller; a better-conditioned unscaled start,
which dkpy's LMI solver needs on these loops). No timed asserts.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import dataclasses  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_dk import anchor_seconds  # noqa: E402  (the anchor of the textbook D-K benchmark)


def _common_mu(plant, K, omega) -> float:
    """Peak complex-mu bound of F_l(P, K) on ``omega`` (iteration 0 of dk_iteration)."""
    from mgrs_design.hinf.dk import DKConvergenceWarning
    from mgrs_design.robust.dk_plant import mu_synthesis
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DKConvergenceWarning)
        return float(mu_synthesis(plant, frequencies=omega, max_iter=0,
                                  initial_controller=K).mu)


def _ours(plant, omega, iterations, order, K0):
    from mgrs_design.hinf.dk import DKConvergenceWarning
    from mgrs_design.robust.dk_plant import mu_synthesis
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DKConvergenceWarning)
        r = mu_synthesis(plant, frequencies=omega, initial_controller=K0, max_iter=iterations,
                         fit_order=order, mu_rtol=0.0)
    dt = time.perf_counter() - t
    return r.mu, (r.Ak, r.Bk, r.Ck, r.Dk), dt, [it.peak_mu for it in r.iterations]


def _dkpy(plant, omega, iterations, order):
    import control as ct
    import dkpy
    blocks = ([dkpy.ComplexFullBlock(1, 1)] * plant.n_delta
              + [dkpy.ComplexFullBlock(plant.n_exogenous, plant.n_performance)])
    dk = dkpy.DkIterFixedOrder(controller_synthesis=dkpy.HinfSynSlicot(),
                               structured_singular_value=dkpy.SsvLmiBisection(n_jobs=None),
                               d_scale_fit=dkpy.DScaleFitSlicot(),
                               n_iterations=iterations, fit_order=order)
    P = ct.ss(plant.A, plant.B, plant.C, plant.D)
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        K, _, mu, res, _ = dk.synthesize(P, plant.nmeas, plant.ncon, omega, blocks)
    dt = time.perf_counter() - t
    K = ct.ss(K)
    return float(mu), (K.A, K.B, K.C, K.D), dt, [float(np.max(r.mu_omega)) for r in res]


def _prescaled(plant, K0, omega):
    """The plant with its Delta channels scaled by the constant diagonal scalings of the
    complex-mu bound of ``F_l(plant, K0)`` at its peak frequency: ``z_i -> d_i z_i``,
    ``w_i -> w_i / d_i`` (a constant diagonal commutes with the structure, so the mu of every
    closed loop is unchanged; only the unscaled start and the conditioning differ)."""
    from mgrs_design.hinf.dk import DKConvergenceWarning
    from mgrs_design.hinf.dk_scalings import complex_mu_upper, scaling_groups
    from mgrs_design.linsys import freqresp_arrays, lft
    from mgrs_design.robust.dk_plant import mu_synthesis
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DKConvergenceWarning)
        w = mu_synthesis(plant, frequencies=omega, max_iter=0,
                         initial_controller=K0).iterations[0].peak_frequency
    G = freqresp_arrays(*lft((plant.A, plant.B, plant.C, plant.D), K0, n_control=plant.ncon,
                             n_measurement=plant.nmeas), np.array([1j * w]))[0]
    zg, wg, ng = scaling_groups(plant.blocks)
    _, x = complex_mu_upper(G, zg, wg, fixed=ng - 1)
    d = np.exp(x - x[ng - 1])
    r = plant.n_delta
    B, C, D = plant.B.copy(), plant.C.copy(), plant.D.copy()
    B[:, :r] /= d[wg[:r]]
    D[:, :r] /= d[wg[:r]]
    C[:r] *= d[zg[:r]][:, None]
    D[:r] *= d[zg[:r]][:, None]
    return dataclasses.replace(plant, B=B, C=C, D=D)


def _nominal_norm(inputs, K) -> float:
    from mgrs_design.hinf import hinfnorm
    from mgrs_design.linsys import is_stable, lft
    from mgrs_design.synthesis.generalized_plant import partitioned_plant
    Pp = partitioned_plant(inputs.loop, inputs.mission, inputs.weights, delay=True)
    cl = lft((Pp.A, Pp.B, Pp.C, Pp.D), K, n_control=Pp.n_control,
             n_measurement=Pp.n_measurement)
    import control as ct
    return float(hinfnorm(ct.ss(*cl))[0]) if is_stable(cl[0]) else float("inf")


def _mixed_rp(inputs, space, K) -> float:
    from mgrs_design.robust.mu_certificate import mixed_mu_certificate, noise_at_specification
    from mgrs_design.robust.perturbed import closed_loop_lft
    closed = closed_loop_lft(inputs.loop, inputs.mission, inputs.weights, space, K)
    return float(mixed_mu_certificate(closed, fixed=noise_at_specification(space),
                                      box_scale=False).peak_mu_rp)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loop", default="roll_yaw")
    ap.add_argument("--root", default=str(REPO))
    ap.add_argument("--iterations", type=int, default=2)
    ap.add_argument("--order", type=int, default=2)
    ap.add_argument("--points", type=int, default=40)
    ap.add_argument("--no-dkpy", action="store_true")
    ap.add_argument("--mixed", action="store_true")
    ap.add_argument("--design", action="store_true")
    ap.add_argument("--prescale", action="store_true",
                    help="scale the Delta channels by constant scalings first (mu unchanged)")
    args = ap.parse_args(argv)
    from threadpoolctl import threadpool_limits

    from mgrs_design import hinf
    from mgrs_design.inputs.project import MISSION_FILE
    from mgrs_design.linsys import as_arrays, frequency_grid
    from mgrs_design.robust.dk_design import synthesize_dk
    from mgrs_design.robust.dk_plant import uncertain_generalized_plant
    from mgrs_design.robust.uncertainty import load_uncertainty, parameter_space
    from mgrs_design.shaping.weights import SynthesisMethod
    from mgrs_design.synthesis.design import load_inputs
    from mgrs_design.synthesis.generalized_plant import partitioned_plant

    with threadpool_limits(limits=1, user_api="blas"):
        inputs = load_inputs(args.loop, args.root)
        space = parameter_space(args.loop, inputs.mission,
                                load_uncertainty(Path(args.root) / MISSION_FILE))
        plant = uncertain_generalized_plant(args.loop, inputs.mission, inputs.weights, space,
                                            reduce=True)
        full = 2 * np.pi * frequency_grid((plant.A, plant.B, plant.C, plant.D),
                                          points_per_decade=20)
        omega = np.geomspace(full[0], full[-1], args.points)
        dense = np.geomspace(full[0], full[-1], 2 * args.points + 1)
        anchor = anchor_seconds()
        print(f"anchor (schur 120x120): {anchor * 1e3:.2f} ms; {args.loop}: {plant.n_delta} "
              f"Delta channels, {plant.A.shape[0]} plant states; {args.iterations} K steps "
              f"after the first, fits of order {args.order}, {args.points}-point grid "
              f"{omega[0]:.3g} to {omega[-1]:.3g} rad/s", flush=True)
        K0 = as_arrays(hinf.hinfsyn(partitioned_plant(args.loop, inputs.mission,
                                                      inputs.weights, delay=True)).K)
        if args.prescale:
            plant = _prescaled(plant, K0, omega)
            print("Delta channels prescaled by the constant scalings of the H-infinity "
                  "design's peak", flush=True)
        rows = [("ours from the H-infinity design",
                 lambda: _ours(plant, omega, args.iterations, args.order, K0)),
                ("ours from the unscaled uncertain plant",
                 lambda: _ours(plant, omega, args.iterations, args.order, None))]
        if not args.no_dkpy:
            try:
                import dkpy  # noqa: F401
                rows.append(("dkpy 0.1.9",
                             lambda: _dkpy(plant, omega, args.iterations, args.order)))
            except ImportError:
                print("dkpy: not installed (optional)")
        times = {}
        for name, run in rows:
            t0 = time.perf_counter()
            try:
                mu, K, dt, peaks = run()
            except KeyboardInterrupt:
                raise
            except BaseException as exc:     # report, do not hide, a run that fails (the
                # LMI solver's Rust panics are BaseExceptions)
                print(f"{name}: failed after {time.perf_counter() - t0:.1f} s "
                      f"({type(exc).__name__}: {str(exc)[:200]})", flush=True)
                continue
            times[name] = dt
            per = ", ".join(f"{p:.4f}" for p in peaks)
            line = (f"{name}: reported mu {mu:.4f} (per iteration {per}); common-grid mu "
                    f"{_common_mu(plant, K, dense):.4f}; controller order {K[0].shape[0]}; "
                    f"design-loop ||N||inf {_nominal_norm(inputs, K):.4f}")
            if args.mixed:
                line += f"; mixed mu_RP {_mixed_rp(inputs, space, K):.4f}"
            print(f"{line}; {dt:.1f} s = {dt / anchor:.0f} anchors", flush=True)
        names = list(times)
        if "dkpy 0.1.9" in times:
            for n in names[:-1]:
                print(f"time ratio dkpy / {n}: {times['dkpy 0.1.9'] / times[n]:.2f}")
        if args.design:
            spec = inputs.weights.synthesis or SynthesisMethod("dk")
            inp = dataclasses.replace(inputs, weights=dataclasses.replace(
                inputs.weights, synthesis=dataclasses.replace(spec, method="dk")))
            t = time.perf_counter()
            r = synthesize_dk(inp)
            dt = time.perf_counter() - t
            m = r.metrics["mu_synthesis"]
            per = ", ".join(f"{it['peak_mu']:.4f}" for it in m["iterations"])
            line = (f"synthesize_dk (the design command's D-K, default grid of "
                    f"{m['grid_points']} points, orders <= {spec.max_order}): peak mu per "
                    f"iteration {per}; exported controller {m['exported_peak_mu']:.4f} "
                    f"({r.metrics['controller_states']} states), ||N||inf {r.gamma:.4f}")
            if args.mixed:
                line += f"; mixed mu_RP {_mixed_rp(inputs, space, r.K):.4f}"
            print(f"{line}; {dt:.1f} s = {dt / anchor:.0f} anchors")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
