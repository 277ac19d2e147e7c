"""``mgrs-design check [--root DIR] [--rebuild]``: the ||N||inf < 1 gate over the design set.

Every loop the project declares (``drag_free``, ``pitch``, ``roll_yaw``) must have its
``designs/<loop>.json`` and ``designs/<loop>.h``; a missing one fails. For each design, read
from the bytes on disk (each file read once), then, independently of the numbers stored in it:

* content digest: the sha256 of the JSON and of the header must be those recorded in
  ``designs/SHA256SUMS`` (the output-set manifest written with the set);
* rebuild P and K from the file and close ``N = F_l(P, K)``; check that N is stable;
* recompute ``||N||inf`` with :func:`mgrs_design.hinf.hinfnorm`; require it below 1 and equal to
  the file's ``gamma`` within ``--gamma-rtol`` (relative);
* compare ``provenance.input_files`` with the current files, and the sample time and delay with
  the mission's ``[sampling]`` table (a stale design fails, naming the change, "run make
  designs");
* discretization: recompute ``controller.discrete`` from ``controller.continuous`` by the
  documented method (Tustin at ``dt``, the stored realization, ``delay_samples`` of output
  delay, :func:`mgrs_design.discretize.controller_discrete`) and require every matrix to agree
  within ``DISCRETE_RTOL_DEFAULT`` times the largest entry of the recomputed ``[A B; C D]``;
* close the discrete loop (:func:`mgrs_design.certify.verify_discrete_loop`): it must be
  stable, and its ||N_d||inf must equal the recorded ``metrics.discrete_gamma``;
* the C header must equal the header regenerated from the JSON, byte for byte.

``--rebuild`` also re-synthesizes every loop in memory from the current input files and
requires the files (JSON, header, manifest) to be byte-identical to the result.

Exit status: 0 all pass, 1 a check failed, 2 a design file is corrupt (unreadable or invalid).
"""

from __future__ import annotations

import hashlib
import math
import sys
from pathlib import Path

from ..errors import ArtifactError
from ._argtypes import relative_tolerance

__all__ = ["register", "run", "check_design", "design_failures", "GAMMA_RTOL_DEFAULT",
           "DISCRETE_RTOL_DEFAULT"]

GAMMA_RTOL_DEFAULT = 1e-9
"""Relative agreement asked between a stored norm and its recomputation. The recomputation is
the same computation on the bit-identical matrices read back from the file (``repr`` floats), so
it reproduces the stored value to rounding; 1e-9 leaves room for another BLAS and still fails a
change in the 7th significant digit (a relative change of at least 1e-7)."""

DISCRETE_RTOL_DEFAULT = 1e-9
"""Agreement of the stored and recomputed discrete controller, relative to the largest entry of
the recomputed ``[A B; C D]`` (same reasoning as :data:`GAMMA_RTOL_DEFAULT`)."""


def register(subparsers) -> None:
    p = subparsers.add_parser("check", help="re-verify every designs/*.json (the ||N||inf < 1 "
                              "gate)", description="Re-verify the design set: every declared "
                              "loop present, content digests, closed-loop stability and "
                              "||N||inf < 1 recomputed from the file, the stored gamma, "
                              "input-file staleness, the discretization, the discrete loop and "
                              "the C header. Exit 0 all pass, 1 a check failed, 2 a design file "
                              "is corrupt.")
    p.add_argument("--root", default=".", help="repository root holding weights/ and designs/ (default: the current "
                        "directory)")
    p.add_argument("--gamma-rtol", type=relative_tolerance, default=GAMMA_RTOL_DEFAULT,
                   help="relative agreement of stored and recomputed norms "
                        f"(default {GAMMA_RTOL_DEFAULT:g})")
    p.add_argument("--rebuild", action="store_true",
                   help="also re-synthesize every loop in memory and compare bytes with the files")
    p.set_defaults(func=run)


def _agree(a: float, b: float, rtol: float) -> bool:
    return abs(a - b) <= rtol * max(abs(a), abs(b))


def _discretization_failures(design, rtol: float) -> list[str]:
    """Lines where ``controller.discrete`` is not the documented discretization of
    ``controller.continuous`` (Tustin, realization, output delay)."""
    import numpy as np

    from ..discretize import controller_discrete

    K, Kd = design.K, design.K_discrete
    real = design.realization if design.realization in ("balanced", "direct") else "balanced"
    want = controller_discrete(K.A, K.B, K.C, K.D, design.dt,
                               delay_samples=design.delay_samples, realization=real)
    scale = max(float(np.max(np.abs(want[k]), initial=0.0)) for k in "ABCD")
    for k in "ABCD":
        got, ref = np.asarray(getattr(Kd, k)), np.asarray(want[k])
        if got.shape != ref.shape:
            return [f"{design.path}: controller.discrete.{k}: expected shape {ref.shape} of the "
                    f"Tustin + {design.delay_samples}-sample-delay discretization of "
                    f"controller.continuous, found {got.shape}"]
        if got.size:
            err = float(np.max(np.abs(got - ref)))
            if err > rtol * scale:
                i = np.unravel_index(int(np.argmax(np.abs(got - ref))), got.shape)
                return [f"{design.path}: controller.discrete.{k}{list(map(int, i))}: expected "
                        f"{ref[i]!r} (Tustin + {design.delay_samples}-sample delay of "
                        f"controller.continuous), found {got[i]!r}; differs by {err:.3g} > "
                        f"{rtol:g} x {scale:.3g}"]
    return []


def design_failures(design, *, root: Path | None, mission, header: bytes | None,
                    h_path: Path, gamma_rtol: float = GAMMA_RTOL_DEFAULT,
                    discrete_rtol: float = DISCRETE_RTOL_DEFAULT):
    """The gate on one parsed design (shared by ``check`` and ``design``'s pre-write gate).

    Parameters
    ----------
    design : Design
    root : Path or None
        Repository root for the staleness check (None skips it).
    mission : Mission
        The ``[sampling]`` table the design must match.
    header : bytes or None
        The header file's bytes (None: the header is missing).
    h_path : Path
        Header path for messages.

    Returns
    -------
    failures : list of str
    summary : str
    """
    from ..artifact.designset import header_mismatch, sampling_mismatch
    from ..artifact.io import stale_inputs
    from ..certify import verify_discrete_loop
    from ..hinf import hinfnorm, is_stable

    name = str(design.path)
    fails: list[str] = []
    if design.path.stem != design.loop:
        fails.append(f"{name}: loop {design.loop!r} stored under the name {design.path.name!r}")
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
            fails.append(f"{name}: gamma in the file {design.gamma!r} disagrees with the "
                         f"recomputed ||F_l(P, K)||inf = {norm!r} (rtol {gamma_rtol:g})")
    stale = stale_inputs(design, root) if root is not None else []
    if stale:
        fails.append(f"{name}: stale: {', '.join(stale)} changed since the design was made; "
                     "run make designs")
    why = sampling_mismatch(design, mission)
    if why:
        fails.append(why)
        stale = stale or ["[sampling]"]
    fails += _discretization_failures(design, discrete_rtol)
    disc = verify_discrete_loop(design)
    if not disc["discrete_stable"]:
        fails.append(f"{name}: the discrete loop (ZOH plant, exported controller) is unstable "
                     f"(spectral radius {disc['discrete_spectral_radius']:.6g})")
    else:
        stored = design.metrics.get("discrete_gamma")
        if (not isinstance(stored, (int, float)) or isinstance(stored, bool)
                or not _agree(float(disc["discrete_gamma"]), float(stored), gamma_rtol)):
            fails.append(f"{name}: metrics.discrete_gamma {stored!r} disagrees with the "
                         f"recomputed discrete ||N_d||inf = {disc['discrete_gamma']!r}")
    if header is None:
        fails.append(f"{h_path}: header missing; run make designs")
    else:
        why = header_mismatch(design, header, h_path)
        if why:
            fails.append(why)
    dg = disc["discrete_gamma"]
    summary = (f"{name}: gamma = {norm:.4f} (file {design.gamma:.4f}), stable = {stable}, "
               f"discrete gamma = {dg if dg is None else format(dg, '.4g')}, "
               f"inputs {'stale' if stale else 'current'}")
    return fails, summary


def _read(path: Path) -> bytes | None:
    """The file's bytes, None when missing; a directory or unreadable file is ArtifactError."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        return None
    except IsADirectoryError:
        raise ArtifactError(f"{path}: <file>: expected a file, found a directory") from None
    except OSError as exc:
        raise ArtifactError(f"{path}: <file>: expected a readable file, found "
                            f"<{exc.strerror or exc}>") from None


def check_design(path: Path, root: Path, mission, *, gamma_rtol: float = GAMMA_RTOL_DEFAULT,
                 manifest: dict | None = None):
    """Check one design file and its header (each read once).

    Parameters
    ----------
    manifest : dict, optional
        ``{file name: sha256}`` of the set's manifest; the JSON and header bytes must match it.

    Returns
    -------
    failures : list of str
    summary : str

    Raises
    ------
    ArtifactError
        The file is missing, unreadable, corrupt or of another schema.
    """
    from ..artifact.io import design_from_bytes

    path = Path(path)
    data = _read(path)
    if data is None:
        raise ArtifactError(f"{path}: expected a design file, found none; run make designs")
    h_path = path.with_suffix(".h")
    header = _read(h_path)
    design = design_from_bytes(data, path)
    fails: list[str] = []
    if manifest is not None:
        for p, raw in ((path, data), (h_path, header)):
            want = manifest.get(p.name)
            if raw is None:
                continue
            got = hashlib.sha256(raw).hexdigest()
            if want is None:
                fails.append(f"{p}: content digest: not listed in SHA256SUMS; run make "
                             "designs")
            elif got != want:
                fails.append(f"{p}: content digest: expected sha256 {want[:16]}... from "
                             f"SHA256SUMS, found {got[:16]}... (changed after it was "
                             "written); run make designs")
    more, summary = design_failures(design, root=root, mission=mission, header=header,
                                    h_path=h_path, gamma_rtol=gamma_rtol)
    return fails + more, summary


def _rebuild_failures(root: Path, loops) -> list[str]:
    from ..artifact.outputset import MANIFEST_NAME, manifest_text
    from ..design import DESIGNS_DIR, design_loops, design_set_files

    made = design_loops(loops, root, write=False)
    files = design_set_files([doc for _, doc, _ in made])
    want = {n: t.encode("utf-8") for n, t in files.items()}
    want[MANIFEST_NAME] = manifest_text(want).encode("utf-8")
    fails = []
    for name, text in want.items():
        path = root / DESIGNS_DIR / name
        try:
            got = path.read_bytes()
        except OSError:
            got = None
        if got != text:
            fails.append(f"{path}: rebuild: expected the bytes re-synthesized from the current "
                         f"inputs, found {'no file' if got is None else 'different bytes'}; "
                         "run make designs")
    return fails


def run(args) -> int:
    from ..artifact.io import LOOPS
    from ..artifact.outputset import MANIFEST_NAME, load_manifest
    from ..design import DESIGNS_DIR, MISSION_FILE
    from ..mission import load_mission

    root = Path(args.root)
    mission = load_mission(root / MISSION_FILE)
    ddir = root / DESIGNS_DIR

    def fail(line):
        print(f"mgrs-design check: FAIL: {line}", file=sys.stderr)

    if not any((ddir / f"{loop}.json").exists() for loop in LOOPS):
        fail(f"no designs in {ddir}; run make designs")
        return 1
    status = 0
    manifest = None
    try:
        manifest = load_manifest(ddir)["files"]
    except ArtifactError as exc:
        fail(f"content digest: {exc}")
        status = 1
    for loop in LOOPS:
        path = ddir / f"{loop}.json"
        if not path.exists() and not path.is_symlink():
            fail(f"{path}: missing: every declared loop ({', '.join(LOOPS)}) needs its design; "
                 "run make designs")
            status = max(status, 1)
            continue
        try:
            fails, summary = check_design(path, root, mission, gamma_rtol=args.gamma_rtol,
                                          manifest=manifest)
        except ArtifactError as exc:
            print(f"mgrs-design check: error: {exc}", file=sys.stderr)
            status = 2
            continue
        if fails:
            for line in fails:
                fail(line)
            status = max(status, 1)
        else:
            print(f"ok {summary}")
    if getattr(args, "rebuild", False):
        fails = _rebuild_failures(root, LOOPS)
        for line in fails:
            fail(line)
        if fails:
            status = max(status, 1)
        else:
            print(f"ok rebuild: {ddir} (every loop's JSON, header and {MANIFEST_NAME}) is "
                  "byte-identical to a fresh synthesis")
    return status
