"""Benchmark of the Monte Carlo engine against the naive loop, in one run.

The naive loop (rebuild P with python-control, close it with ``StateSpace.lft``, poles,
``control.linfnorm``) runs on a subset and is extrapolated linearly to the full count (said so
in the output); the batched engine runs on every sample. The ratio is the figure of merit (both
measured in the same process, on the same machine load). Run from the repository root:

    .venv/bin/python benchmarks/bench_mc.py [--samples 10000] [--jobs 2] [--naive 20]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=10000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--naive", type=int, default=20, help="naive-loop subset size")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--model-samples", type=int, default=200,
                    help="samples of the uncertainty-model run (all 20 parameters)")
    args = ap.parse_args(argv)

    from mgrs_design.artifact.io import read_design
    from mgrs_design.design import load_inputs
    from mgrs_design import robust as rb
    from mgrs_design.robust import montecarlo as mc
    from mgrs_design.robust.executors import run_chunks

    inp = load_inputs("drag_free")
    design = read_design("designs/drag_free.json")
    box = rb.box_from_mission(inp.mission)
    samples = rb.draw_samples(box, args.samples, args.seed)

    t0 = time.perf_counter()
    fam = rb.family_from_design(design, inp.mission, inp.weights)
    t_setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = run_chunks(fam, samples, jobs=args.jobs, progress=False)
    t_batch = time.perf_counter() - t0

    sub = samples[: args.naive]
    t0 = time.perf_counter()
    stable, ref = rb.reference_evaluate(inp.mission, inp.weights, design.K.abcd(), sub)
    t_naive = (time.perf_counter() - t0) / len(sub)
    err = float(np.max(np.abs(res.hinf[: len(sub)] - ref) / ref))

    n_cl = fam.nstates
    total_naive = t_naive * args.samples
    print(f"closed loop: {n_cl} states (varying block {fam.varying.size}); "
          f"Hamiltonian {2 * n_cl} x {2 * n_cl}")
    print(f"naive loop: {t_naive * 1e3:.1f} ms/sample on {len(sub)} samples, extrapolated to "
          f"{args.samples}: {total_naive:.1f} s")
    print(f"batched engine: {args.samples} certified samples in {t_batch:.2f} s with --jobs "
          f"{args.jobs} (+ {t_setup:.2f} s setup), {t_batch / args.samples * 1e3:.2f} ms/sample")
    print(f"ratio naive/batched: {total_naive / t_batch:.1f}")
    print(f"goal 10,000 samples in <= 10 s: "
          f"{'met' if t_batch * 10000 / args.samples <= 10 else 'NOT met'} "
          f"({t_batch * 10000 / args.samples:.1f} s per 10,000)")
    print(f"Hamiltonian tests per sample: {np.bincount(res.tests).tolist()}; "
          f"max |batched - naive| / naive on the subset: {err:.2e}")
    _uncertainty_model(inp, design, args)
    return 0


def _uncertainty_model(inp, design, args) -> None:
    """The same comparison over the ``[uncertainty]`` model (20 parameters, 93 states): the
    ``mc`` engine (stability and certified ||N||inf only, the figure this benchmark is about)
    against the naive loop (perturbed plant rebuilt by python-control, poles, linfnorm)."""
    import control as ct

    from mgrs_design.robust.executors import map_chunks
    from mgrs_design.robust.loop_mc import default_omega, draw_deltas
    from mgrs_design.robust.loop_robustness import LoopModel
    from mgrs_design.robust.perturbed import (closed_loop_lft, perturbed_closed_loop,
                                              physical_lft)
    from mgrs_design.robust.uncertainty import load_uncertainty, parameter_space

    space = parameter_space("drag_free", inp.mission, load_uncertainty(inp.mission.source))
    K = design.K.abcd()
    cl = closed_loop_lft("drag_free", inp.mission, inp.weights, space, K)
    model = LoopModel("drag_free", cl, physical_lft("drag_free", inp.mission, space), K)
    deltas = draw_deltas(len(space.names), args.model_samples, args.seed)
    omega = default_omega(model)
    t0 = time.perf_counter()
    hinf = np.concatenate(map_chunks(_certified_chunk, (cl, deltas, omega), len(deltas),
                                     jobs=args.jobs, chunk_size=50))
    t_fast = time.perf_counter() - t0
    sub = deltas[: args.naive]
    t0 = time.perf_counter()
    ref = []
    for d in sub:
        N = perturbed_closed_loop("drag_free", inp.mission, inp.weights, space, K,
                                  cl.coords.physical(d))
        assert np.max(N.poles().real) < 0
        ref.append(float(ct.linfnorm(N)[0]))
    t_naive = (time.perf_counter() - t0) / len(sub)
    err = float(np.max(np.abs(hinf[: len(sub)] - ref) / np.array(ref)))
    print(f"uncertainty model ({len(space.names)} parameters, {cl.A.shape[0]} states): "
          f"engine {t_fast / len(deltas) * 1e3:.1f} ms/sample ({len(deltas)} samples, --jobs "
          f"{args.jobs}), naive {t_naive * 1e3:.1f} ms/sample ({len(sub)} samples): ratio "
          f"{t_naive * len(deltas) / t_fast:.1f}; max |engine - naive| / naive {err:.1e}")


def _certified_chunk(shared, a, b):
    from mgrs_design.robust.loop_mc import certified_hinf

    cl, deltas, omega = shared
    out = np.full(b - a, np.inf)
    for k in range(a, b):
        A, B, C, D = cl.at(deltas[k])
        if np.max(np.linalg.eigvals(A).real) < 0:
            out[k - a] = certified_hinf(A, B, C, D, omega)[0]
    return out


if __name__ == "__main__":
    raise SystemExit(main())
