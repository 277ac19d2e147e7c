"""Benchmark: the validation simulator, both loops and allocation every step, against an anchor.

Times, in one process: the closed loop with the allocator in it (every 10 Hz step), the same
loop with ideal actuators (no allocator), and an **anchor**: a bare Python loop doing one
small matrix-vector product per drag-free step (the least any per-step simulation loop must
cost). The ratios loop / anchor are the machine-independent numbers (goal: within 3x the anchor
with allocation every step); the real-time factor is the machine-dependent one.

Run after ``make designs``:
``.venv/bin/python benchmarks/bench_sim.py [--hours H] [--controller json|c] [--designs DIR]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from mgrs_design.mission import load_mission
from mgrs_design.sim.artifacts import load_controllers
from mgrs_design.sim.runner import SimOptions, simulate
from mgrs_design.sim.truth_config import load_truth
from mgrs_design.thrusters.allocator import Allocator
from mgrs_design.thrusters.geometry import load_geometry, thruster_config

GOAL_RATIO = 3.0   # 8 h with both loops and allocation every step within 3x the anchor


def anchor(steps: int, nz: int, rng) -> float:
    """Seconds for ``steps`` iterations of ``z = A @ z + e[k]`` with an ``nz``-state ``A``."""
    A = rng.standard_normal((nz, nz)) / (2 * np.sqrt(nz))
    e = rng.standard_normal((steps, nz))
    z = np.zeros(nz)
    t0 = time.perf_counter()
    for k in range(steps):
        z = A @ z + e[k]
    return time.perf_counter() - t0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--hours", type=float, default=1.0)
    p.add_argument("--controller", choices=("json", "c"), default="json")
    p.add_argument("--designs", default="designs")
    args = p.parse_args(argv)

    mission = load_mission()
    truth = load_truth()
    build = Path("build") / "bench_sim"
    ctrls = load_controllers(args.designs, mission, kind=args.controller, root=".",
                             build_dir=build)
    cfg = thruster_config(load_geometry(), mission)
    opt = SimOptions(hours=args.hours, seed=0)
    sim_s = args.hours * 3600.0

    t0 = time.perf_counter()
    res = simulate(mission, truth, ctrls, cfg.matrix, options=opt,
                   allocator=Allocator(cfg, smoothing=0.1), kind=args.controller)
    full = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate(mission, truth, ctrls, cfg.matrix, options=opt, allocator=None,
             kind=args.controller)
    ideal = time.perf_counter() - t0
    steps = res.force_cmd.shape[0]
    t_alloc = float(np.sum(res.allocation_times_s))
    nz = 9 + 9 + sum(c.matrices[0].shape[0] for c in ctrls.values()
                     if c.matrices is not None)
    t_anchor = anchor(steps, nz, np.random.default_rng(0))
    print(f"simulated {args.hours:g} h ({steps} drag-free steps), controller {args.controller}")
    print(f"loop + allocation  {full:7.2f} s   real-time factor {sim_s / full:7.0f}   "
          f"loop / anchor = {full / t_anchor:.1f} (goal <= {GOAL_RATIO:g})")
    print(f"  of which allocator {t_alloc:6.2f} s   ({t_alloc / steps * 1e6:.0f} us per call)")
    print(f"ideal actuators    {ideal:7.2f} s   loop / anchor = {ideal / t_anchor:.1f}")
    print(f"anchor loop        {t_anchor:7.2f} s   ({nz} states, one matvec per step)")
    print(f"8 h projected      {full * 8 / args.hours:7.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
