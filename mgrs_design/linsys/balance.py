"""Exact diagonal state scaling by powers of two (LAPACK xGEBAL through scipy)."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["balance_states", "scale_states"]


def balance_states(A, B=None, C=None, *, coupling: str = "norms") -> np.ndarray:
    """Diagonal power-of-two state scaling that balances a realization.

    LAPACK's ``xGEBAL`` (Parlett-Reinsch / Osborne iteration, via
    ``scipy.linalg.matrix_balance`` without permutation). Its factors are powers of two, so
    the scaled system has the same transfer function bit for bit in exact arithmetic.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B, C : ndarray, optional
        Input and output matrices. Without them only ``A`` is balanced.
    coupling : {"norms", "blocks"}
        How ``B`` and ``C`` enter. ``"norms"``: the square matrix ``[[A, b], [c, 0]]`` with
        ``b`` the row 1-norms of ``B`` and ``c`` the column 1-norms of ``C``, so that each
        state's row ``[A[i, :], B[i, :]]`` and column ``[A[:, i]; C[:, i]]`` are balanced
        together as in SLICOT TB01ID; the extra index's factor is divided out.
        ``"blocks"``: the zero-padded square matrix ``[[A, B], [C, 0]]`` (inputs and outputs
        take part in the iteration; their factors are dropped).

    Returns
    -------
    s : ndarray, shape (n,)
        The balanced system is ``(S^-1 A S, S^-1 B, C S)`` with ``S = diag(s)``; see
        :func:`scale_states`.

    Examples
    --------
    >>> s = balance_states(np.array([[0.0, 1e6], [1e-6, 0.0]]))
    >>> bool(np.all(np.log2(s) == np.round(np.log2(s))))
    True
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0] if A.size else 0
    if n == 0:
        return np.ones(0)
    if B is None and C is None:
        _, (scale, _) = sla.matrix_balance(A, permute=False, separate=True)
        return scale
    B = np.zeros((n, 0)) if B is None else np.asarray(B, dtype=float)
    C = np.zeros((0, n)) if C is None else np.asarray(C, dtype=float)
    if coupling == "norms":
        N = np.zeros((n + 1, n + 1))
        N[:n, :n] = A
        N[:n, n] = np.abs(B).sum(axis=1) if B.size else 0.0
        N[n, :n] = np.abs(C).sum(axis=0) if C.size else 0.0
        _, (scale, _) = sla.matrix_balance(N, permute=False, separate=True)
        return scale[:n] / scale[n]
    if coupling == "blocks":
        m, p = B.shape[1], C.shape[0]
        k = max(m, p)
        M = np.zeros((n + k, n + k))
        M[:n, :n], M[:n, n:n + m], M[n:n + p, :n] = A, B, C
        _, (scale, _) = sla.matrix_balance(M, permute=False, separate=True)
        return scale[:n]
    raise ValueError(f"balance_states: coupling must be 'norms' or 'blocks', found {coupling!r}")


def scale_states(s, A, B, C):
    """``(S^-1 A S, S^-1 B, C S)`` with ``S = diag(s)`` (exact for power-of-two ``s``)."""
    s = np.asarray(s, dtype=float)
    return A * s[None, :] / s[:, None], B / s[:, None], C * s[None, :]
