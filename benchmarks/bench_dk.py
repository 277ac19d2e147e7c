"""Benchmark of D-K iteration (:func:`mgrs_design.hinf.dk.dk_iteration`) beside dkpy.

Run: ``.venv/bin/python benchmarks/bench_dk.py [--iterations N] [--order K]``

The problem is Skogestad and Postlethwaite's robust-performance design for the distillation
column (*Multivariable Feedback Control*, 2nd ed. 2005, Sec. 8.12.4;
:func:`mgrs_design.hinf.dk_examples.distillation_rp_plant`), with the structure of two scalar
input uncertainties and the 2 x 2 performance block, ``--iterations`` K steps after the
unscaled one with every scaling fitted at ``--order`` (the book: 3 and 4), on dkpy's grid
(61 points, 1e-3 to 1e3 rad/s). The book reports peak mu 1.1818 for ``D = I`` and a scaled
norm of 1.019 after three iterations; the best value known is 0.974 (Lundstrom 1994).

Ours runs twice: with plain log-magnitude least-squares fits (``reweight=0``, the fitting of
dkpy and of the book's toolbox) and with the default reweighted fits. For each run it prints
its own reported mu, the peak complex-mu bound of its controller
re-evaluated by one common routine on a denser grid (481 points) with the same plant arrays,
the controller's order, and the wall time, also as a ratio to an anchor computation run in
the same process (the real Schur form of a fixed seeded 120 x 120 matrix). dkpy (PyPI
``dkpy``, with its ``HinfSynSlicot`` K step, ``SsvLmiBisection`` mu bound and
``DScaleFitSlicot`` fits, as its README's example) is optional: without it the line says so.
It is not a dependency of the package; install it in a scratch environment, e.g.
``pip install --no-deps --target /tmp/dkpy_pkgs dkpy==0.1.9`` and run with
``PYTHONPATH=/tmp/dkpy_pkgs``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

_ANCHOR = np.random.default_rng(0).standard_normal((120, 120))


def anchor_seconds() -> float:
    """Median of five timings of the anchor (the real Schur form of a seeded 120 x 120)."""
    import scipy.linalg as sla
    times = []
    for _ in range(5):
        t = time.perf_counter()
        sla.schur(_ANCHOR)
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def _common_mu(plant, K) -> float:
    """Peak complex-mu bound of F_l(P, K) on 481 points, 1e-4 to 1e3 rad/s."""
    from mgrs_design.hinf.dk_examples import DISTILLATION_BLOCKS
    from mgrs_design.hinf.dk_scalings import complex_mu_upper, scaling_groups
    from mgrs_design.linsys import freqresp_arrays, lft
    (A, B, C, D), ny, nu = plant
    zg, wg, ng = scaling_groups(DISTILLATION_BLOCKS)
    w = np.logspace(-4, 3, 481)
    G = freqresp_arrays(*lft((A, B, C, D), K, n_control=nu, n_measurement=ny), 1j * w)
    x, peak = None, 0.0
    for Gk in G:
        b, x = complex_mu_upper(Gk, zg, wg, x0=x, fixed=ng - 1)
        peak = max(peak, b)
    return peak


def _ours(plant, omega, iterations, order, reweight):
    from mgrs_design.hinf.dk import DKConvergenceWarning, dk_iteration
    from mgrs_design.hinf.dk_examples import DISTILLATION_BLOCKS
    (A, B, C, D), ny, nu = plant
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DKConvergenceWarning)
        r = dk_iteration(A, B, C, D, ny, nu, DISTILLATION_BLOCKS, frequencies=omega,
                         max_iter=iterations, fit_order=order, mu_rtol=0.0,
                         reweight=reweight)
    dt = time.perf_counter() - t
    return r.mu, (r.Ak, r.Bk, r.Ck, r.Dk), dt, [it.peak_mu for it in r.iterations]


def _dkpy(omega, iterations, order):
    import dkpy
    import control as ct
    eg = dkpy.example_skogestad2006_p325()
    dk = dkpy.DkIterFixedOrder(controller_synthesis=dkpy.HinfSynSlicot(),
                               structured_singular_value=dkpy.SsvLmiBisection(),
                               d_scale_fit=dkpy.DScaleFitSlicot(),
                               n_iterations=iterations, fit_order=order)
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        K, _, mu, res, _ = dk.synthesize(
            eg["P"], eg["n_y"], eg["n_u"], omega,
            [dkpy.ComplexFullBlock(1, 1), dkpy.ComplexFullBlock(1, 1),
             dkpy.ComplexFullBlock(2, 2)])
    dt = time.perf_counter() - t
    K = ct.ss(K)
    return float(mu), (K.A, K.B, K.C, K.D), dt, [float(np.max(r.mu_omega)) for r in res]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--order", type=int, default=4)
    args = ap.parse_args(argv)
    from mgrs_design.hinf.dk_examples import distillation_rp_plant
    plant = distillation_rp_plant()
    omega = np.logspace(-3, 3, 61)
    anchor = anchor_seconds()
    print(f"anchor (schur 120x120): {anchor * 1e3:.2f} ms; {args.iterations} iterations, "
          f"fits of order {args.order}, 61-point grid")
    rows = [("mgrs_design dk_iteration, plain least-squares fits (reweight=0)",
             lambda: _ours(plant, omega, args.iterations, args.order, 0)),
            ("mgrs_design dk_iteration, default reweighted fits",
             lambda: _ours(plant, omega, args.iterations, args.order, 2))]
    try:
        import dkpy  # noqa: F401
        rows.append(("dkpy " + dkpy.__version__ if hasattr(dkpy, "__version__") else "dkpy",
                     lambda: _dkpy(omega, args.iterations, args.order)))
    except ImportError:
        print("dkpy: not installed (optional; see the module docstring)")
    times = {}
    for name, run in rows:
        mu, K, dt, peaks = run()
        times[name] = dt
        per = ", ".join(f"{p:.4f}" for p in peaks)
        print(f"{name}: reported mu {mu:.4f} (per iteration {per}); common-grid mu "
              f"{_common_mu(plant, K):.4f}; controller order {K[0].shape[0]}; {dt:.2f} s = "
              f"{dt / anchor:.0f} anchors")
    if len(times) == 3:
        a, _, b = times.values()
        print(f"time ratio dkpy / ours (plain fits): {b / a:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
