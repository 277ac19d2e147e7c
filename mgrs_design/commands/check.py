"""``mgrs-design check [--root DIR]``: the ||N||inf < 1 gate over every ``designs/*.json``.

For each design, read through the artifact reader (schema, shapes, NaN, sample times against the
mission file), then, independently of the numbers stored in the file:

* rebuild P and K from the file and close ``N = F_l(P, K)``; check that N is stable;
* recompute ``||N||inf`` with :func:`mgrs_design.hinf.hinfnorm`; require it below 1 and equal to
  the file's ``gamma`` within ``--gamma-rtol``;
* compare ``provenance.input_files`` with the current files (a stale design fails, naming the
  design, the changed files and "run make designs");
* close the discrete loop (:func:`mgrs_design.discretize.verify_discrete_loop`): it must be
  stable, and its ||N_d||inf must equal the recorded ``metrics.discrete_gamma``;
* check the C header ``designs/<loop>.h`` (:func:`mgrs_design.artifact.c_header.verify_header`).

Exit status: 0 all pass, 1 a check failed, 2 a design file is corrupt (unreadable or invalid).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..errors import ArtifactError
from ._argtypes import relative_tolerance

__all__ = ["register", "run", "check_design", "GAMMA_RTOL_DEFAULT"]

GAMMA_RTOL_DEFAULT = 1e-5
"""Relative agreement asked between a stored norm and its recomputation (the norms are computed
to ``rtol = 1e-7``; the file stores ``repr`` floats, so the matrices are bit-identical)."""


def register(subparsers) -> None:
    p = subparsers.add_parser("check", help="re-verify every designs/*.json (the ||N||inf < 1 "
                              "gate)", description="Re-verify every designs/*.json: closed-loop "
                              "stability and ||N||inf < 1 recomputed from the file, the stored "
                              "gamma, input-file staleness, the discrete loop and the C header. "
                              "Exit 0 all pass, 1 a check failed, 2 a design file is corrupt.")
    p.add_argument("--root", default=".", help="repository root holding weights/ and designs/ (default: the current "
                        "directory)")
    p.add_argument("--gamma-rtol", type=relative_tolerance, default=GAMMA_RTOL_DEFAULT,
                   help="relative agreement of stored and recomputed norms "
                        f"(default {GAMMA_RTOL_DEFAULT:g})")
    p.set_defaults(func=run)


def _agree(a: float, b: float, rtol: float) -> bool:
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def check_design(path: Path, root: Path, mission, *, gamma_rtol: float = GAMMA_RTOL_DEFAULT):
    """Check one design file.

    Returns
    -------
    failures : list of str
        One line per failed check (empty: the design passes).
    summary : str
        The recomputed figures.

    Raises
    ------
    ArtifactError
        The file is unreadable, corrupt or of another schema.
    """
    from ..artifact.c_header import verify_header
    from ..artifact.io import read_design, stale_inputs
    from ..discretize import verify_discrete_loop
    from ..hinf import hinfnorm, is_stable

    design = read_design(path, mission=mission)
    name = str(path)
    fails: list[str] = []
    if path.stem != design.loop:
        fails.append(f"{name}: loop {design.loop!r} stored under the name {path.name!r}")
    P = design.P.to_statespace()
    K = design.K.to_statespace()
    N = P.lft(K, design.n_control, design.n_measurement)
    stable = bool(is_stable(N.A))
    norm = math.inf
    if not stable:
        fails.append(f"{name}: closed loop F_l(P, K) is unstable")
    else:
        norm, _ = hinfnorm(N)
        norm = float(norm)
        if not norm < 1.0:
            fails.append(f"{name}: ||F_l(P, K)||inf = {norm:.6g} is not below 1")
        if not _agree(norm, design.gamma, gamma_rtol):
            fails.append(f"{name}: gamma in the file {design.gamma:.9g} disagrees with the "
                         f"recomputed ||F_l(P, K)||inf = {norm:.9g}")
    stale = stale_inputs(design, root)
    if stale:
        fails.append(f"{name}: stale: {', '.join(stale)} changed since the design was made; "
                     "run make designs")
    disc = verify_discrete_loop(design)
    if not disc["discrete_stable"]:
        fails.append(f"{name}: the discrete loop (ZOH plant, exported controller) is unstable "
                     f"(spectral radius {disc['discrete_spectral_radius']:.6g})")
    else:
        stored = design.metrics.get("discrete_gamma")
        if stored is None or not _agree(float(disc["discrete_gamma"]), float(stored),
                                        gamma_rtol):
            fails.append(f"{name}: metrics.discrete_gamma {stored!r} disagrees with the "
                         f"recomputed discrete ||N_d||inf = {disc['discrete_gamma']:.9g}")
    fails += verify_header(path.with_suffix(".h"), design)
    dg = disc["discrete_gamma"]
    summary = (f"{name}: gamma = {norm:.4f} (file {design.gamma:.4f}), stable = {stable}, "
               f"discrete gamma = {dg if dg is None else format(dg, '.4g')}, "
               f"inputs {'stale' if stale else 'current'}")
    return fails, summary


def run(args) -> int:
    from ..design import DESIGNS_DIR, MISSION_FILE
    from ..mission import load_mission

    root = Path(args.root)
    mission = load_mission(root / MISSION_FILE)
    paths = sorted((root / DESIGNS_DIR).glob("*.json"))
    if not paths:
        print(f"mgrs-design check: FAIL: no designs in {root / DESIGNS_DIR}; run make designs",
              file=sys.stderr)
        return 1
    status = 0
    for path in paths:
        try:
            fails, summary = check_design(path, root, mission, gamma_rtol=args.gamma_rtol)
        except ArtifactError as exc:
            print(f"mgrs-design check: error: {exc}", file=sys.stderr)
            status = 2
            continue
        if fails:
            for line in fails:
                print(f"mgrs-design check: FAIL: {line}", file=sys.stderr)
            status = max(status, 1)
        else:
            print(f"ok {summary}")
    return status
