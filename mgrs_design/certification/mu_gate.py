"""The certificate gates of ``check``: each committed design's mixed-mu certificate re-verified.

Two named gates per loop, on ``designs/<loop>.certificate.npz`` (written by ``mgrs-design
certify``, :mod:`mgrs_design.robust.design_certificate`):

* **mu certificate**: the file is present, listed in ``designs/SHA256SUMS`` with the sha256 of
  its bytes, bound to the design on disk (its ``loop`` and ``design_file`` name the loop, its
  ``design_sha256`` is the sha256 of ``designs/<loop>.json``: a certificate made for an earlier
  design is *stale*), and it passes the independent verifier
  (:func:`mgrs_design.artifact.mu_certificate_check.verify_certificate`: from the file alone,
  numpy eigenvalue computations only, no code shared with the maker): the scalings commute
  with the block structure, the D-G inequality holds at every listed frequency and the
  Hamiltonian intervals cover the whole axis, so ``mu(M(jw)) <= max beta`` for every ``w``;
* **robust performance**: the verified level ``max beta`` (the upper bound of ``mu_RP`` over
  the whole mission box at the specified noise levels) is below 1 (main-loop theorem, Packard
  and Doyle 1993, Theorem 4.3).

What the file shows is reported per loop (:class:`CertificateCheck`): ``robust_performance``
(the level below 1), ``robust_stability`` and ``peak_mu_rp_upper`` (the level). Robust
stability is shown by the level below 1 (the Delta block's rows and columns of the inequality
are a principal part of it, so the same scalings restricted to them bound ``mu_RS`` by the same
level), or by the file's robust-stability part (the ``rs_*`` keys: the same certificate for the
Delta block ``M11`` alone, :func:`mgrs_design.artifact.mu_certificate_check.stability_part`,
verified by the same routine; ``peak_mu_rs_upper`` its level) below 1. A refused
robust-stability part refuses the file.
"""

from __future__ import annotations

import hashlib
import math
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mgrs_design.artifact.designset import certificate_name
from mgrs_design.errors import InputError

__all__ = ["CertificateCheck", "certificate_check", "MU_GATE", "RP_GATE"]

MU_GATE = "mu certificate"
RP_GATE = "robust performance"


@dataclass(frozen=True)
class CertificateCheck:
    """The certificate gates of one loop.

    Attributes
    ----------
    loop : str
    file : Path
    verdict : str
        ``"verified"``, ``"missing"``, ``"stale"`` or ``"refused"``.
    robust_stability, robust_performance : bool
        What the verified, current file shows (False otherwise).
    peak_mu_rp_upper : float or None
        The verified level ``max beta`` (None unless verified).
    peak_mu_rs_upper : float or None
        The verified level of the file's robust-stability part (None without one).
    frequencies : int
        Listed frequencies of the file.
    seconds : float
        Time the independent verification took.
    failures : list of str
        One line per failure, each naming the file and its gate (:data:`MU_GATE`,
        :data:`RP_GATE`) and saying what fixes it.
    """

    loop: str
    file: Path
    verdict: str
    robust_stability: bool = False
    robust_performance: bool = False
    peak_mu_rp_upper: float | None = None
    frequencies: int = 0
    seconds: float = 0.0
    failures: list = field(default_factory=list)
    peak_mu_rs_upper: float | None = None

    def as_dict(self) -> dict:
        """The JSON report (no timing)."""
        return {"file": str(self.file), "verdict": self.verdict,
                "robust_stability": self.robust_stability,
                "robust_performance": self.robust_performance,
                "peak_mu_rp_upper": self.peak_mu_rp_upper,
                "peak_mu_rs_upper": self.peak_mu_rs_upper, "frequencies": self.frequencies}

    @property
    def summary(self) -> str:
        """What passed, for the loop's ``ok`` line."""
        if self.verdict != "verified":
            return f"mu certificate {self.verdict}"
        rs = ("" if self.peak_mu_rs_upper is None
              else f"mu_RS <= {self.peak_mu_rs_upper:.4g}, ")
        return (f"mu certificate verified ({self.frequencies} frequencies): {rs}mu_RP <= "
                f"{self.peak_mu_rp_upper:.4g} over the mission box, robust stability "
                f"{'shown' if self.robust_stability else 'not shown'}, robust performance "
                f"{'certified' if self.robust_performance else 'not certified'}")


def _text(z, key: str) -> str | None:
    if key not in z.files:
        return None
    a = z[key]
    return str(a[()]) if a.dtype.kind == "U" and a.ndim == 0 else None


def _binding(path: Path) -> dict:
    """The text members that bind the file to its design (None where absent or not text)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: _text(z, k) for k in ("loop", "design_file", "design_sha256")}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(str(path), "certificate", "a readable .npz certificate file",
                         f"<{type(exc).__name__}: {exc}>") from None


def _stability_level(path: Path) -> tuple[float | None, str | None]:
    """The file's robust-stability part as the independent verifier finds it
    (:func:`mgrs_design.artifact.mu_certificate_check.stability_level`)."""
    from mgrs_design.artifact.mu_certificate_check import stability_level

    with np.load(path, allow_pickle=False) as z:
        return stability_level({k: z[k] for k in z.files})


def certificate_check(designs_dir, loop: str, manifest: dict | None, *,
                      design_bytes: bytes | None = None) -> CertificateCheck:
    """Both certificate gates on ``<designs_dir>/<loop>.certificate.npz``.

    Parameters
    ----------
    designs_dir : path-like
        The design set.
    loop : str
    manifest : dict or None
        ``{file name: sha256}`` of ``SHA256SUMS`` (None: the manifest is unreadable, reported
        by the set's own check).
    design_bytes : bytes, optional
        The bytes of ``<loop>.json`` as checked (default: read the file).

    Returns
    -------
    CertificateCheck
    """
    from mgrs_design.artifact.mu_certificate_check import verify_certificate

    ddir = Path(designs_dir)
    path = ddir / certificate_name(loop)
    jpath = ddir / f"{loop}.json"
    fix = f"run mgrs-design certify {loop} (make designs makes every certificate)"
    if not path.is_file():
        return CertificateCheck(loop, path, "missing", failures=[
            f"{path}: {MU_GATE}: missing: every design needs its certificate over the "
            f"mission box; {fix}"])
    raw = path.read_bytes()
    fails = []
    if manifest is not None:
        want, got = manifest.get(path.name), hashlib.sha256(raw).hexdigest()
        if want is None:
            fails.append(f"{path}: {MU_GATE}: not listed in SHA256SUMS; {fix}")
        elif want != got:
            fails.append(f"{path}: {MU_GATE}: content digest: expected sha256 {want[:16]}... "
                         f"from SHA256SUMS, found {got[:16]}... (changed after it was "
                         f"written); {fix}")
    try:
        bind = _binding(path)
    except InputError as exc:
        return CertificateCheck(loop, path, "refused",
                                failures=fails + [f"{path}: {MU_GATE}: {exc}; {fix}"])
    if design_bytes is None:
        design_bytes = jpath.read_bytes() if jpath.is_file() else b""
    sha = hashlib.sha256(design_bytes).hexdigest()
    stale = False
    if bind["loop"] != loop or bind["design_file"] != jpath.name:
        fails.append(f"{path}: {MU_GATE}: expected the certificate of loop {loop!r} "
                     f"({jpath.name}), found loop {bind['loop']!r} ({bind['design_file']!r}); "
                     f"{fix}")
        stale = True
    elif bind["design_sha256"] != sha:
        made = "no design" if bind["design_sha256"] is None else \
            f"the design with sha256 {bind['design_sha256'][:16]}..."
        fails.append(f"{path}: {MU_GATE}: stale: made for {made}, {jpath.name} is now "
                     f"{sha[:16]}... (the design changed since); {fix}")
        stale = True
    t0 = time.perf_counter()
    v = verify_certificate(path)
    rs_level, rs_fail = _stability_level(path) if v.valid else (None, None)
    seconds = time.perf_counter() - t0
    if not v.valid or rs_fail:
        why = v.failures if not v.valid else [f"robust-stability part: {rs_fail}"]
        more = f" (and {len(why) - 3} more)" if len(why) > 3 else ""
        fails.append(f"{path}: {MU_GATE}: refused by the independent check: "
                     f"{'; '.join(why[:3])}{more}; {fix}")
        return CertificateCheck(loop, path, "refused", frequencies=v.frequencies,
                                seconds=seconds, failures=fails)
    level = float(v.level)
    trusted = not fails                     # listed, current and bound to this design
    shown = bool(trusted and math.isfinite(level) and level < 1.0)
    stable = bool(trusted and (shown or (rs_level is not None and rs_level < 1.0)))
    verdict = "stale" if stale else ("refused" if fails else "verified")
    if trusted and not shown:
        fails.append(f"{path}: {RP_GATE}: the verified certificate bounds mu_RP by {level:.4g} "
                     "over the whole mission box at the specified noise levels, not below 1 "
                     f"(robust performance not certified); retune weights/{loop}.toml, then "
                     f"run mgrs-design design {loop} and mgrs-design certify {loop}")
    return CertificateCheck(loop, path, verdict, stable, shown, level if trusted else None,
                            v.frequencies, seconds, fails, rs_level if trusted else None)
