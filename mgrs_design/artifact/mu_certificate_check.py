"""Independent check of a mixed-mu certificate file (``certificate.npz``) from the file alone.

Shares no code with the routine that made the file: only numpy (eigenvalues, linear solves) on
the file's arrays. What is checked, in order (any failure refuses the certificate and names it):

1. the keys and shapes: ``A`` (n x n), ``B`` (n x m), ``C`` (m x n), ``D`` (m x m), ``blocks``
   (k x 3 integers: kind 0 repeated real / 1 repeated complex / 2 full complex, rows, cols,
   square, summing to m), ``frequencies_rad_s`` (p, finite, >= 0, increasing), ``Dscale`` and
   ``Gscale`` (p x m x m), ``beta`` (p, positive), ``interval_argument`` (text);
2. ``A`` stable (every eigenvalue in the open left half plane);
3. at every listed frequency: ``Dscale`` Hermitian and positive definite, ``Gscale`` Hermitian,
   both zero off the block diagonal, ``Dscale`` a multiple of the identity on full complex
   blocks, ``Gscale`` zero on complex blocks (the scalings commute with the structure);
4. at every listed frequency, with ``M = C (jw I - A)^-1 B + D``, the LMI
   ``M^H D M + j (G M - M^H G) - beta^2 D`` is negative definite: its largest eigenvalue, after
   the congruence by ``D^-1/2``, is below ``-tol`` with ``tol = 1e3 m eps (||D^1/2 M D^-1/2||^2
   + 2 ||D^-1/2 G D^-1/2|| ||D^1/2 M D^-1/2|| + beta^2)`` (rounding of the products);
5. between the listed frequencies, the argument stated in the file (Hamiltonian intervals): for
   each listed point the eigenvalues of ``H = Acal - Bcal Rcal^-1 Ccal`` on the imaginary axis
   (``|Re lambda| <= 1e-6 |lambda| + 1e-10 max |lambda|``, conservatively) bound the open
   interval where ``Phi(jw) = [M; I]^H Pi [M; I]`` stays negative definite; the intervals must
   overlap and cover ``[0, inf)`` (the unbounded one needs ``Phi(inf) < 0``);
6. the level: ``max beta``; ``robust_performance`` when it is below 1.

A file may also carry a robust-stability part (``rs_*`` keys, :func:`stability_part`): the same
certificate for the Delta block ``M11`` alone, checked by the same steps; its level bounds
``mu_RS``.

``[0, inf)`` suffices: the realization is real, so ``M(-jw)`` is the complex conjugate of
``M(jw)``, whose mu is the same (conjugation maps the structure onto itself).

:func:`verify_certificate` returns a :class:`CertificateVerdict`; it raises nothing for a bad
file except :class:`~mgrs_design.errors.InputError` when the file cannot be read at all.
"""

from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mgrs_design.errors import InputError

__all__ = ["CertificateVerdict", "verify_certificate", "verify_arrays", "stability_part",
           "stability_level", "REQUIRED_KEYS"]

REQUIRED_KEYS = ("A", "B", "C", "D", "blocks", "frequencies_rad_s", "Dscale", "Gscale", "beta",
                 "interval_argument")
_RTOL_AXIS, _ATOL_AXIS = 1e-6, 1e-10


@dataclass(frozen=True)
class CertificateVerdict:
    """The verdict on one certificate file.

    Attributes
    ----------
    valid : bool
        Every check passed: ``mu(M(jw)) <= level`` for every ``w >= 0``.
    level : float
        ``max beta`` (``inf`` when the file is refused).
    robust_performance : bool
        ``valid`` and ``level < 1``.
    failures : list of str
        What failed, one line each (empty when valid).
    frequencies : int
    """

    valid: bool
    level: float
    robust_performance: bool
    failures: list = field(default_factory=list)
    frequencies: int = 0

    def as_dict(self) -> dict:
        return {"valid": self.valid, "level": self.level,
                "robust_performance": self.robust_performance, "failures": list(self.failures),
                "frequencies": self.frequencies}


def _load(path: Path) -> dict:
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(str(path), "certificate", "a readable .npz certificate file",
                         f"<{type(exc).__name__}: {exc}>") from None


def _norm2(X: np.ndarray) -> float:
    """Spectral norm from the eigenvalues of ``X^H X``."""
    if X.size == 0:
        return 0.0
    return float(math.sqrt(max(float(np.linalg.eigvalsh(X.conj().T @ X)[-1]), 0.0)))


def _structure_masks(blocks: np.ndarray, m: int):
    """Block-diagonal mask, the slices of full complex blocks and of complex blocks."""
    mask = np.zeros((m, m), dtype=bool)
    full, cplx = [], []
    o = 0
    for kind, rows, cols in blocks:
        sl = slice(o, o + int(rows))
        mask[sl, sl] = True
        if kind == 2:
            full.append(sl)
        if kind in (1, 2):
            cplx.append(sl)
        o += int(rows)
    return mask, full, cplx


def _shape_failures(z: dict) -> list[str]:
    out = [f"missing key {k!r}" for k in REQUIRED_KEYS if k not in z]
    if out:
        return out
    A, B, C, D = z["A"], z["B"], z["C"], z["D"]
    n = A.shape[0] if A.ndim == 2 else -1
    m = D.shape[0] if D.ndim == 2 else -1
    if A.shape != (n, n) or D.shape != (m, m) or B.shape != (n, m) or C.shape != (m, n):
        out.append(f"A, B, C, D: expected shapes (n, n), (n, m), (m, n), (m, m), found "
                   f"{A.shape}, {B.shape}, {C.shape}, {D.shape}")
    bl = z["blocks"]
    if bl.ndim != 2 or bl.shape[1] != 3 or not np.issubdtype(bl.dtype, np.integer):
        out.append(f"blocks: expected k x 3 integers, found {bl.dtype} {bl.shape}")
    else:
        if np.any(~np.isin(bl[:, 0], (0, 1, 2))):
            out.append("blocks: kind must be 0, 1 or 2")
        if np.any(bl[:, 1] != bl[:, 2]) or np.any(bl[:, 1] < 1):
            out.append("blocks: expected square blocks of size >= 1 (rows = cols)")
        if int(bl[:, 1].sum()) != m:
            out.append(f"blocks: sizes sum to {int(bl[:, 1].sum())}, M has {m} rows")
    w, Ds, Gs, beta = z["frequencies_rad_s"], z["Dscale"], z["Gscale"], z["beta"]
    p = w.shape[0] if w.ndim == 1 else -1
    if w.ndim != 1 or p < 1 or not np.all(np.isfinite(w)) or np.any(w < 0) or \
            np.any(np.diff(w) <= 0):
        out.append("frequencies_rad_s: expected finite, >= 0, increasing")
    if Ds.shape != (p, m, m) or Gs.shape != (p, m, m) or beta.shape != (p,):
        out.append(f"Dscale, Gscale, beta: expected ({p}, {m}, {m}) and ({p},), found "
                   f"{Ds.shape}, {Gs.shape}, {beta.shape}")
    elif not np.all(np.isfinite(beta)) or np.any(beta <= 0):
        out.append("beta: expected finite and positive")
    for k in ("A", "B", "C", "D", "Dscale", "Gscale"):
        if not np.all(np.isfinite(z[k])):
            out.append(f"{k}: not finite")
    if z["interval_argument"].dtype.kind != "U":
        out.append("interval_argument: expected text")
    return out


def _scaling_failures(i: int, Dm, Gm, mask, full, cplx) -> list[str]:
    out = []
    scale = max(float(np.max(np.abs(Dm))), 1e-300)
    gscale = max(float(np.max(np.abs(Gm))), scale)
    if np.max(np.abs(Dm - Dm.conj().T)) > 1e-12 * scale:
        out.append(f"frequency {i}: Dscale not Hermitian")
    if np.max(np.abs(Gm - Gm.conj().T), initial=0.0) > 1e-12 * gscale:
        out.append(f"frequency {i}: Gscale not Hermitian")
    if np.any(Dm[~mask] != 0) or np.any(Gm[~mask] != 0):
        out.append(f"frequency {i}: a scaling is nonzero off the block diagonal")
    for sl in full:
        blk = Dm[sl, sl]
        d = blk[0, 0]
        if np.max(np.abs(blk - d * np.eye(blk.shape[0]))) > 1e-12 * scale:
            out.append(f"frequency {i}: Dscale not a multiple of I on a full complex block")
    for sl in cplx:
        if np.any(Gm[sl, sl] != 0):
            out.append(f"frequency {i}: Gscale nonzero on a complex block")
    lam = np.linalg.eigvalsh(0.5 * (Dm + Dm.conj().T))
    if lam[0] <= 0:
        out.append(f"frequency {i}: Dscale not positive definite (smallest eigenvalue "
                   f"{lam[0]:.3g})")
    return out


def _lmi_negative(M, Dm, Gm, b) -> tuple[bool, float]:
    """Whether the LMI holds strictly at ``M`` (after the congruence by ``D^-1/2``)."""
    Dm = 0.5 * (Dm + Dm.conj().T)
    lam, V = np.linalg.eigh(Dm)
    Dh = (V * np.sqrt(lam)) @ V.conj().T
    Ti = (V / np.sqrt(lam)) @ V.conj().T
    Mh, Gh = Dh @ M @ Ti, Ti @ Gm @ Ti
    Y = Mh.conj().T @ Mh + 1j * (Gh @ Mh - Mh.conj().T @ Gh) - b * b * np.eye(M.shape[0])
    top = float(np.linalg.eigvalsh(0.5 * (Y + Y.conj().T))[-1])
    nm, ng = _norm2(Mh), _norm2(Gh)
    tol = 1e3 * M.shape[0] * np.finfo(float).eps * (nm * nm + 2 * ng * nm + b * b)
    return top < -tol, top


def _hamiltonian_interval(A, B, C, Dd, Dm, Gm, b, w) -> tuple[float, float]:
    n = A.shape[0]
    Bc, Cc, Dc = B.astype(complex), C.astype(complex), Dd.astype(complex)
    R = Dc.conj().T @ Dm @ Dc - 1j * Dc.conj().T @ Gm + 1j * Gm @ Dc - b * b * Dm
    R = 0.5 * (R + R.conj().T)
    Acal = np.block([[A.astype(complex), np.zeros((n, n))],
                     [-Cc.conj().T @ Dm @ Cc, -A.T.astype(complex)]])
    Bcal = np.vstack([Bc, -Cc.conj().T @ (Dm @ Dc - 1j * Gm)])
    Ccal = np.hstack([(Dc.conj().T @ Dm + 1j * Gm) @ Cc, Bc.conj().T])
    try:
        lam = np.linalg.eigvals(Acal - Bcal @ np.linalg.solve(R, Ccal))
    except np.linalg.LinAlgError:
        return (w, w)
    if not np.all(np.isfinite(lam)):
        return (w, w)
    axis = np.abs(lam.real) <= _RTOL_AXIS * np.abs(lam) + _ATOL_AXIS * np.max(np.abs(lam))
    f = np.sort(lam.imag[axis])
    if np.any(f == w):
        return (w, w)
    lo = float(f[f < w].max()) if np.any(f < w) else -math.inf
    hi = float(f[f > w].min()) if np.any(f > w) else math.inf
    if math.isinf(hi) and np.linalg.eigvalsh(R)[-1] >= 0:
        hi = w          # unbounded only when Phi(inf) < 0
    return (lo, hi)


def verify_certificate(path) -> CertificateVerdict:
    """Check ``path`` (a ``certificate.npz``) as described in the module docstring.

    Returns
    -------
    CertificateVerdict
    """
    return verify_arrays(_load(Path(path)))


def stability_part(z: dict) -> dict | None:
    """The robust-stability certificate a file may carry beside its robust-performance one.

    Its keys are ``rs_blocks``, ``rs_frequencies_rad_s``, ``rs_Dscale``, ``rs_Gscale`` and
    ``rs_beta``; its system is the Delta block of ``M``, ``M11 = C1 (jwI - A)^-1 B1 + D11``
    (``B1`` the first ``r`` columns of ``B``, ``C1`` the first ``r`` rows of ``C``, ``D11`` their
    block of ``D``, ``r`` the sizes of ``rs_blocks`` summed), and ``rs_blocks`` must be the
    blocks of ``blocks`` but the last (the performance block). Returns the arrays of that
    certificate in the keys :func:`verify_arrays` checks (so the same checks apply, and its
    level bounds ``mu_RS``), ``None`` when the file carries no such part, and a dict holding
    only ``failure`` (one line) when it is malformed.
    """
    keys = ("rs_blocks", "rs_frequencies_rad_s", "rs_Dscale", "rs_Gscale", "rs_beta")
    if not any(k in z for k in keys):
        return None
    missing = [k for k in keys if k not in z]
    if missing:
        return {"failure": f"missing key {missing[0]!r} of the robust-stability part"}
    bl, full = np.asarray(z["rs_blocks"]), np.asarray(z.get("blocks", np.zeros((0, 3))))
    if (bl.ndim != 2 or full.ndim != 2 or bl.shape[1:] != (3,) or full.shape[0] < 1
            or bl.shape != (full.shape[0] - 1, 3) or np.any(bl != full[:-1])):
        return {"failure": "rs_blocks: expected the blocks of M but the last (the Delta "
                           "structure)"}
    r = int(bl[:, 1].sum())
    return {"A": z["A"], "B": np.asarray(z["B"])[:, :r], "C": np.asarray(z["C"])[:r],
            "D": np.asarray(z["D"])[:r, :r], "blocks": bl,
            "frequencies_rad_s": z["rs_frequencies_rad_s"], "Dscale": z["rs_Dscale"],
            "Gscale": z["rs_Gscale"], "beta": z["rs_beta"],
            "interval_argument": z.get("interval_argument", np.array(0))}


def verify_arrays(z: dict) -> CertificateVerdict:
    """:func:`verify_certificate` on the arrays of a file already read (``{key: array}``)."""
    fails = _shape_failures(z)
    if fails:
        return CertificateVerdict(False, math.inf, False, fails, 0)
    A, B, C, Dd = (np.asarray(z[k], dtype=float) for k in ("A", "B", "C", "D"))
    w, Ds, Gs, beta = z["frequencies_rad_s"], z["Dscale"], z["Gscale"], z["beta"]
    m, n = Dd.shape[0], A.shape[0]
    if n and np.max(np.linalg.eigvals(A).real) >= 0:
        fails.append("A: not stable (an eigenvalue in the closed right half plane)")
    mask, full, cplx = _structure_masks(z["blocks"], m)
    intervals = []
    for i in range(w.size):
        Dm, Gm = Ds[i].astype(complex), Gs[i].astype(complex)
        f = _scaling_failures(i, Dm, Gm, mask, full, cplx)
        if f:
            fails += f
            continue
        M = C @ np.linalg.solve(1j * w[i] * np.eye(n) - A, B) + Dd if n else Dd.astype(complex)
        ok, top = _lmi_negative(M, Dm, Gm, float(beta[i]))
        if not ok:
            fails.append(f"frequency {i} ({w[i]:.6g} rad/s): the LMI does not hold at beta "
                         f"{beta[i]:.6g} (largest scaled eigenvalue {top:.3g})")
            continue
        intervals.append(_hamiltonian_interval(A, B, C, Dd, Dm, Gm, float(beta[i]), w[i]))
    if not fails:
        reach, ok = 0.0, False
        todo = sorted(intervals)
        while True:
            nxt = [hi for lo, hi in todo if lo < reach < hi]
            if not nxt:
                break
            reach = max(nxt)
            if math.isinf(reach):
                ok = True
                break
        if not ok:
            fails.append(f"frequency intervals: [0, inf) not covered (covered up to "
                         f"{reach:.6g} rad/s)")
    level = float(np.max(beta)) if not fails else math.inf
    valid = not fails
    return CertificateVerdict(valid, level, bool(valid and level < 1.0), fails, int(w.size))


def stability_level(z: dict) -> tuple[float | None, str | None]:
    """The robust-stability part of a file's arrays (:func:`stability_part`) as this verifier
    finds it: ``(level, None)`` when verified, ``(None, None)`` when the file has no part or
    its maker covered no level, ``(None, why)`` when it is refused."""
    part = stability_part(z)
    if part is None:
        return None, None
    if "failure" in part:
        return None, part["failure"]
    if np.asarray(part["frequencies_rad_s"]).size == 0:
        return None, None                  # the maker found no level it could cover
    v = verify_arrays(part)
    return (float(v.level), None) if v.valid else (None, "; ".join(v.failures[:3]))
