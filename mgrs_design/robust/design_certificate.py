"""The committed certificates: ``designs/<loop>.certificate.npz`` for each exported controller.

:func:`certify_designs` is what ``mgrs-design certify`` (and ``make designs``, after ``design
all``) runs. For each loop it reads the verified, current design set
(:func:`~mgrs_design.artifact.designset.load_design_set`), closes the loop's mission box
(``--model mission``: the ``[uncertainty]`` table, every noise scale at the specification) with
the design's exported controller (:func:`~.perturbed.closed_loop_lft`) and makes its mixed-mu
certificate with the maker ``mgrs-design mc`` uses (:func:`~.mu_certificate.mixed_mu_certificate`
with :func:`~.mu_certificate.noise_at_specification`, the file checked by the independent
verifier before anything is claimed, :func:`~.run.claimed_certificate`), with a
robust-stability part for the Delta block alone (:func:`stability_certificate`: the
robust-performance certificate bounds ``mu_RS`` only by its own level). Each file also holds
what binds it to its design (:data:`BINDING_KEYS`): the loop, the design file's name and the
sha256 of its bytes, so that ``check`` refuses a certificate whose design changed since
(:mod:`mgrs_design.certification.mu_gate`).

The certificates are members of the design set: they are committed with
:func:`~mgrs_design.artifact.outputset.commit_set` into ``designs/`` together with the set's
other members (carried unchanged, listed in the one ``SHA256SUMS``), so a reader holding the
set's lock sees a whole set. A certificate whose bytes are those already committed is kept and
nothing is written when every one is. The same design set, mission file and package give
byte-identical files (the maker is deterministic, the archive has fixed member times).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from mgrs_design.artifact.designset import certificate_members, certificate_name

__all__ = ["BINDING_KEYS", "MODEL", "RS_GRID_POINTS", "RS_LEVEL_STEPS", "CertifyResult",
           "stability_certificate", "design_certificate", "certify_designs"]

MODEL = "mission"
"""The model of what varies that the committed certificates cover (:data:`~.uncertainty.MODELS`)."""

BINDING_KEYS = ("loop", "design_file", "design_sha256", "model", "noise_levels")
"""Text members of a committed certificate besides the verifier's arrays: the loop, the design
file it certifies (``<loop>.json``), the sha256 of that file's bytes, the model of what varies
(``mission``) and the noise levels (``specification``: every noise scale at 1)."""


@dataclass(frozen=True)
class CertifyResult:
    """One loop's certificate as :func:`certify_designs` made it.

    Attributes
    ----------
    loop : str
    path : Path
        ``designs/<loop>.certificate.npz``.
    summary : dict
        The maker's figures (:meth:`~.mu_certificate.MuCertificate.as_dict`) and the
        independent verifier's (``verified``, ``verified_level``, ``robust_performance``, ...),
        as ``mc`` reports them, and ``design_sha256``.
    data : bytes
        The file's bytes.
    written : bool
        False when the committed file already had these bytes.
    seconds : float
        Time to make the certificate.
    """

    loop: str
    path: Path
    summary: dict
    data: bytes
    written: bool
    seconds: float

    @property
    def line(self) -> str:
        """One summary line: the verified level, what it certifies, written or kept."""
        s = self.summary
        lvl, rs = s.get("verified_level"), s.get("robust_stability_level")
        level = "refused by the independent check" if lvl is None else f"mu_RP <= {lvl:.4g}"
        if rs is not None:
            level = f"mu_RS <= {rs:.4g}, {level}"
        state = ("robust stability " + ("shown" if s["robust_stability"] else "not shown")
                 + ", robust performance "
                 + ("certified" if s["robust_performance"] else "not certified"))
        return (f"{self.loop}: {level} over the {MODEL} box at the specified noise levels "
                f"({state}; peak mu_RP {_num(s.get('peak_mu_rp'))}, lower bound "
                f"{_num(s.get('peak_mu_rp_lower'))}; {s['listed_frequencies']} frequencies); "
                f"{'wrote' if self.written else 'kept'} {self.path}")


def _num(x) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.4g}"


RS_GRID_POINTS = 6
"""Log-spaced frequencies (besides 0) where the robust-stability part starts its scalings; the
cover adds points where their intervals do not meet (:func:`~.certificate.cover`)."""

RS_LEVEL_STEPS = (1.01, 1.05, 1.2)
"""Levels tried for the robust-stability part, as factors of the largest bound found at the
starting frequencies (the first that the intervals cover is kept; bounded attempts)."""


def stability_certificate(arrays: dict, *, max_iter: int = 200,
                          max_points: int = 200) -> dict:
    """The robust-stability part of a certificate: the Delta block ``M11`` of the certificate's
    ``M`` (its blocks but the performance one) certified over the whole axis by the same cover
    (:func:`~.certificate.cover`) at a level near its own peak.

    The robust-performance certificate bounds ``mu_RS`` only by its own level (the Delta rows
    and columns of its inequality are a principal part of it); a loop whose ``mu_RP`` bound is
    1 or more can still be robustly stable, and this part shows it. Starting scalings: the D-G
    descent (:func:`~.mu_descent.mixed_mu_descent`) at 0 and :data:`RS_GRID_POINTS`
    frequencies over the closed loop's poles; the level is the largest of those bounds times
    the first factor of :data:`RS_LEVEL_STEPS` that the cover reaches (below 1 when possible).

    Returns
    -------
    dict
        ``rs_blocks``, ``rs_frequencies_rad_s``, ``rs_Dscale``, ``rs_Gscale``, ``rs_beta``
        (empty frequency arrays when no level was covered), the keys
        :func:`mgrs_design.artifact.mu_certificate_check.stability_part` reads.
    """
    from mgrs_design.linsys import frequency_grid_rad_s
    from mgrs_design.robust.certificate import cover
    from mgrs_design.robust.mixed_mu import Structure
    from mgrs_design.robust.mu_descent import mixed_mu_descent
    from mgrs_design.robust.mu_sweep import Realization

    bl = np.asarray(arrays["blocks"])[:-1]
    r = int(bl[:, 1].sum())
    st = Structure(tuple(int(k) for k in bl[:, 0]), tuple(int(n) for n in bl[:, 1]))
    A = np.asarray(arrays["A"], dtype=float)
    real = Realization(A, arrays["B"][:, :r], arrays["C"][:r], arrays["D"][:r, :r], st, st,
                       np.asarray(arrays["parameter_index"]), r, 0, 0)
    empty = {"rs_blocks": st.as_array(), "rs_frequencies_rad_s": np.zeros(0),
             "rs_Dscale": np.zeros((0, r, r), dtype=complex),
             "rs_Gscale": np.zeros((0, r, r), dtype=complex), "rs_beta": np.zeros(0)}
    if r == 0:
        return empty
    pts, peak = [], 0.0
    for w in np.unique(np.concatenate([[0.0], frequency_grid_rad_s(A, RS_GRID_POINTS)])):
        b = mixed_mu_descent(real.at(w), st, max_iter=max_iter)
        pts.append((float(w), b.D, b.G))
        peak = max(peak, float(b.upper))
    for factor in RS_LEVEL_STEPS:
        level = peak * factor
        if peak < 1.0 <= level:
            level = 0.5 * (peak + 1.0)     # keep the decision: below 1 if it can be
        cov = cover(real, pts, level, max_points=max_points, max_iter=max_iter)
        if cov.covered:
            return {**empty, "rs_frequencies_rad_s": cov.w, "rs_Dscale": cov.D,
                    "rs_Gscale": cov.G, "rs_beta": cov.beta}
    return empty


def design_certificate(loop: str, mission, uncertainty, weights, design, design_sha256: str,
                       path: Path | None = None) -> tuple[dict, bytes]:
    """The certificate of one exported controller over its loop's mission box.

    Parameters
    ----------
    loop : str
    mission, uncertainty, weights
        The loop's inputs (:func:`mgrs_design.synthesis.design.load_inputs`,
        :func:`~.uncertainty.load_uncertainty`).
    design : Design
        The verified design (its continuous controller closes the loop).
    design_sha256 : str
        sha256 of the design file's bytes, written into the certificate.
    path : Path, optional
        Where the file goes (named in the summary's ``file``).

    Returns
    -------
    summary : dict
        See :attr:`CertifyResult.summary`.
    data : bytes
        The ``.npz`` bytes.
    """
    from mgrs_design.robust.mu_certificate import mixed_mu_certificate, noise_at_specification
    from mgrs_design.robust.perturbed import closed_loop_lft
    from mgrs_design.robust.run import claimed_certificate
    from mgrs_design.robust.uncertainty import model_space

    space = model_space(loop, mission, uncertainty, MODEL)
    closed = closed_loop_lft(loop, mission, weights, space, design.K.abcd())
    cert = mixed_mu_certificate(closed, loop=loop, fixed=noise_at_specification(space))
    binding = {"loop": loop, "design_file": f"{loop}.json", "design_sha256": design_sha256,
               "model": MODEL, "noise_levels": "specification"}
    rs = stability_certificate(cert.arrays)
    cert = dataclasses.replace(cert, arrays={**cert.arrays, **rs,
                                             **{k: np.array(v) for k, v in binding.items()}})
    summary, data = claimed_certificate(cert, None if path is None else path.parent)
    rs_level, refused = _stability_level(data)
    if refused:                 # check would refuse the file: claim nothing of it
        summary.update(verified=False, robust_performance=False, verified_level=None)
        summary["verification_failures"] = [f"robust-stability part: {refused}"]
    summary["robust_stability_level"] = rs_level
    rp_level = summary.get("verified_level")
    summary["robust_stability"] = bool((rp_level is not None and rp_level < 1.0)
                                       or (rs_level is not None and rs_level < 1.0))
    if path is not None:
        summary["file"] = str(path)
    summary["design_sha256"] = design_sha256
    summary["fixed_at_specification"] = sorted(noise_at_specification(space))
    return summary, data


def _stability_level(data: bytes) -> tuple[float | None, str | None]:
    """The robust-stability part of the file's bytes as the independent verifier finds it
    (:func:`mgrs_design.artifact.mu_certificate_check.stability_level`)."""
    import io

    from mgrs_design.artifact.mu_certificate_check import stability_level

    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return stability_level({k: z[k] for k in z.files})


def certify_designs(root, loops: Iterable[str], *,
                    progress: Callable[[str], None] | None = None) -> list[CertifyResult]:
    """Make and commit the certificate of every loop in ``loops`` into ``<root>/designs``.

    Parameters
    ----------
    root : path-like
        The project folder.
    loops : iterable of str
        The loops to certify (each must have its verified, current design).
    progress : callable, optional
        ``progress(line)`` before each loop's certificate (the long part, tens of seconds).

    Returns
    -------
    list of CertifyResult

    Raises
    ------
    ArtifactError
        The design set is missing, tampered with or stale, or ``designs/`` holds a file of a
        certificate's name that its manifest does not list (one line; nothing is written), or
        ``designs/`` cannot be written.
    InputError
        A bad ``[uncertainty]`` table.
    """
    import time

    from threadpoolctl import threadpool_limits

    from mgrs_design.artifact.designset import load_design_set, set_members
    from mgrs_design.artifact.outputset import MANIFEST_NAME, commit_set, load_manifest
    from mgrs_design.errors import ArtifactError
    from mgrs_design.artifact.validation import LOOPS as DECLARED
    from mgrs_design.inputs.project import DESIGNS_DIR, MISSION_FILE
    from mgrs_design.robust.uncertainty import load_uncertainty
    from mgrs_design.synthesis.design import load_inputs

    say = progress or (lambda line: None)
    root = Path(root)
    ddir = root / DESIGNS_DIR
    loops = list(loops)
    inputs = {loop: load_inputs(loop, root) for loop in loops}   # every input checked first
    uncertainty = load_uncertainty(root / MISSION_FILE)
    mission = inputs[loops[0]].mission
    designs = load_design_set(ddir, mission, root, loops=loops)
    listed = load_manifest(ddir)["files"]
    for loop in loops:              # never replace a file the set does not list
        path = ddir / certificate_name(loop)
        if (path.exists() or path.is_symlink()) and path.name not in listed:
            raise ArtifactError(f"{path}: expected no file or the certificate listed in "
                                f"{MANIFEST_NAME}, found a file the set does not list (not "
                                "written by certify); move it away, then run certify again")
    out = []
    with threadpool_limits(limits=1, user_api="blas"):     # the same bytes on every run
        for loop in loops:
            say(f"certify {loop} (mixed mu over the {MODEL} box)")
            t0 = time.perf_counter()
            path = ddir / certificate_name(loop)
            summary, data = design_certificate(loop, mission, uncertainty,
                                               inputs[loop].weights, designs[loop],
                                               listed[f"{loop}.json"], path)
            same = listed.get(path.name) == hashlib.sha256(data).hexdigest()
            out.append(CertifyResult(loop, path, summary, data, not same,
                                     time.perf_counter() - t0))
    if any(r.written for r in out):
        members = set_members(DECLARED) + certificate_members(DECLARED)
        files = {r.path.name: r.data for r in out}
        commit_set(ddir, files, carry=[m for m in members if m not in files],
                   keep_other_files=True)
    return out
