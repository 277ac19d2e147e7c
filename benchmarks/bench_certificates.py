"""Benchmark: the committed certificates, made by ``certify`` and re-verified by ``check``.

On a temporary copy of the project (weights and the committed design set), in one process:

* making each loop's certificate (:func:`mgrs_design.robust.design_certificate.certify_designs`,
  what ``mgrs-design certify`` runs; the committed certificates are used instead when they are
  current, unless ``--remake``);
* ``check``'s certificate gates on it (:func:`mgrs_design.certification.mu_gate.
  certificate_check`: digest, binding, the independent verifier; goal <= 10 s per loop), as a
  ratio against two anchors measured in the same process: making the certificate, and one
  complex eigenvalue decomposition of a matrix the size of the verifier's Hamiltonian
  (``2n x 2n``, ``n`` the certificate's states) -- the verifier's unit of work, one per listed
  frequency;
* the whole ``check`` of the set with and without the certificate gates
  (:func:`mgrs_design.certification.gate.check_design_set`).

Run: ``.venv/bin/python benchmarks/bench_certificates.py [--loop pitch] [--remake]``.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
LOOPS = ("drag_free", "pitch", "roll_yaw")


def _copy(dest: Path) -> Path:
    shutil.copytree(ROOT / "weights", dest / "weights")
    shutil.copytree(ROOT / "designs", dest / "designs")
    return dest


def _eig_anchor(n: int, repeats: int = 20) -> float:
    """Median time of ``numpy.linalg.eigvals`` of a seeded complex ``2n x 2n`` matrix."""
    rng = np.random.default_rng(0)
    H = rng.standard_normal((2 * n, 2 * n)) + 1j * rng.standard_normal((2 * n, 2 * n))
    t = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        np.linalg.eigvals(H)
        t.append(time.perf_counter() - t0)
    return statistics.median(t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loop", default="all", choices=["all", *LOOPS])
    ap.add_argument("--remake", action="store_true",
                    help="make every certificate even when the committed one is current")
    args = ap.parse_args()
    from threadpoolctl import threadpool_limits

    from mgrs_design.artifact.outputset import load_manifest
    from mgrs_design.certification.gate import check_design_set
    from mgrs_design.certification.mu_gate import certificate_check
    from mgrs_design.inputs.mission import load_mission
    from mgrs_design.robust.design_certificate import certify_designs

    loops = LOOPS if args.loop == "all" else (args.loop,)
    with threadpool_limits(limits=1, user_api="blas"), tempfile.TemporaryDirectory() as tmp:
        root = _copy(Path(tmp) / "p")
        ddir = root / "designs"
        made = {}
        for loop in loops:
            listed = load_manifest(ddir)["files"]
            current = certificate_check(ddir, loop, listed).verdict == "verified"
            if current and not args.remake:
                made[loop] = None
                continue
            t = time.perf_counter()
            (res,) = certify_designs(root, (loop,))
            made[loop] = time.perf_counter() - t
        listed = load_manifest(ddir)["files"]
        for loop in loops:
            t = time.perf_counter()
            c = certificate_check(ddir, loop, listed)
            t_gate = time.perf_counter() - t
            with np.load(ddir / f"{loop}.certificate.npz") as z:
                n = z["A"].shape[0]
            t_eig = _eig_anchor(n)
            rs = "n/a" if c.peak_mu_rs_upper is None else f"{c.peak_mu_rs_upper:.4g}"
            line = (f"{loop}: {c.verdict}, mu_RS <= {rs}, mu_RP <= {c.peak_mu_rp_upper:.4g}, "
                    f"{c.frequencies} frequencies, {n} states; check's certificate gates "
                    f"{t_gate:.3f} s (goal 10 s) = {t_gate / t_eig:.0f} x one eig of a "
                    f"{2 * n} x {2 * n} complex matrix ({t_eig * 1e3:.2f} ms)")
            if made[loop] is not None:
                line += f"; making it {made[loop]:.1f} s, ratio {t_gate / made[loop]:.4f}"
            else:
                line += "; (the committed certificate, current: not remade)"
            print(line)
        mission = load_mission(root / "weights" / "mission.toml")
        for certs in (False, True):
            t = time.perf_counter()
            res = check_design_set(root, mission, LOOPS, certificates=certs)
            dt = time.perf_counter() - t
            print(f"check of the set, certificate gates {'on' if certs else 'off'}: "
                  f"{dt:.2f} s (status {res.status})")


if __name__ == "__main__":
    main()
