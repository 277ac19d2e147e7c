"""Eigenvalues of a real Hamiltonian matrix by SLICOT MB03XD (structure preserving).

``H = [[A, G], [Q, -A^T]]`` with ``G`` and ``Q`` symmetric has its eigenvalues in pairs
``(lambda, -lambda)``. MB03XD (Benner, Mehrmann and Xu 1998: the symplectic URV and periodic
Schur decompositions) computes them backward stably *and* keeps the pairing in finite
precision, so an eigenvalue on the imaginary axis comes out with a real part of exactly zero
instead of a rounding-sized one. It is the eigensolver SLICOT's AB13DD (python-control's
``linfnorm``) uses for the same imaginary-axis test. On the 148 x 148 Hamiltonian of the
drag-free closed loop it takes about 0.75 of the time of LAPACK's general ``dgeev``.

slycot compiles SLICOT into its extension module and exports every routine's symbol, but wraps
only some of them in Python; MB03XD is called here through :mod:`ctypes` (Fortran calling
convention: every argument by reference, the four character lengths appended). Where the
symbol is not available (another slycot build) :func:`hamiltonian_eigenvalues` falls back to
``numpy.linalg.eigvals`` of the full matrix, and says which one it used.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os

import numpy as np

__all__ = ["hamiltonian_eigenvalues", "hamiltonian_block_eigenvalues",
           "structured_solver_available"]


@functools.lru_cache(maxsize=1)
def _mb03xd():
    """The MB03XD entry point of slycot's extension module, or ``None``."""
    try:
        import slycot
    except ImportError:                     # pragma: no cover - slycot is a dependency
        return None
    for path in sorted(glob.glob(os.path.join(slycot.__path__[0], "_wrapper*"))):
        try:
            lib = ctypes.CDLL(path)
            fn = lib.mb03xd_
        except (OSError, AttributeError):
            continue
        fn.restype = None
        return fn
    return None


def structured_solver_available() -> bool:
    """Whether SLICOT's MB03XD could be loaded from slycot."""
    return _mb03xd() is not None


def _ref(x):
    return ctypes.byref(x)


def hamiltonian_eigenvalues(H, *, structured: bool = True) -> tuple[np.ndarray, str]:
    """All ``2 n`` eigenvalues of the Hamiltonian ``H`` (2n x 2n).

    Parameters
    ----------
    H : array_like
        ``[[A, G], [Q, -A^T]]``; ``G`` and ``Q`` are read from their upper and lower triangles
        respectively (MB03XD's convention), so an asymmetry at rounding level is a backward
        perturbation of that size.
    structured : bool
        Use MB03XD when it is available (default); ``False`` forces ``numpy.linalg.eigvals``.

    Returns
    -------
    eigenvalues : ndarray of complex, shape (2 n,)
        With MB03XD: its ``n`` eigenvalues of non-positive real part and their negatives (an
        eigenvalue pair on the imaginary axis is returned once by MB03XD, with a non-negative
        imaginary part; the negative is its conjugate).
    solver : str
        ``"MB03XD"`` or ``"dgeev"``.

    Raises
    ------
    ValueError
        ``H`` is not square of even order.
    np.linalg.LinAlgError
        MB03XD's periodic QR algorithm did not converge (``INFO > 0``).
    """
    H = np.asarray(H, dtype=float)
    if H.ndim != 2 or H.shape[0] != H.shape[1] or H.shape[0] % 2:
        raise ValueError(f"hamiltonian_eigenvalues: expected a square matrix of even order, "
                         f"found shape {H.shape}")
    n = H.shape[0] // 2
    return hamiltonian_block_eigenvalues(H[:n, :n], H[:n, n:], H[n:, :n], structured=structured)


def hamiltonian_block_eigenvalues(A, G, Q, *,
                                  structured: bool = True) -> tuple[np.ndarray, str]:
    """:func:`hamiltonian_eigenvalues` of ``[[A, G], [Q, -A^T]]`` given by its blocks (the
    Monte Carlo engines form them directly and never assemble the ``2 n x 2 n`` matrix)."""
    n = A.shape[0]
    fn = _mb03xd() if structured else None
    if fn is None or n == 0:
        if not n:
            return np.zeros(0, dtype=complex), "dgeev"
        return np.linalg.eigvals(np.block([[A, G], [Q, -A.T]])), "dgeev"
    a = np.array(A, dtype=float, order="F")
    qg = np.zeros((n, n + 1), order="F")
    qg[:, :n] = np.tril(Q)                   # lower triangle of Q in columns 1..n
    qg[:, 1:] += np.triu(G)                  # upper triangle of G in columns 2..n+1
    t = np.zeros((n, n), order="F")
    dummy = np.zeros(1)
    wr, wi, scale = np.zeros(n), np.zeros(n), np.zeros(n)
    ldwork = max(1, 7 * n + n * n)
    dwork = np.zeros(ldwork)
    N, one, LDW = ctypes.c_int(n), ctypes.c_int(1), ctypes.c_int(ldwork)
    ilo, info = ctypes.c_int(0), ctypes.c_int(0)
    p = [x.ctypes.data_as(ctypes.c_void_p) for x in (a, qg, t, dummy, wr, wi, scale, dwork)]
    fn(b"B", b"E", b"N", b"N", _ref(N), p[0], _ref(N), p[1], _ref(N), p[2], _ref(N),
       p[3], _ref(one), p[3], _ref(one), p[3], _ref(one), p[3], _ref(one), p[4], p[5],
       _ref(ilo), p[6], p[7], _ref(LDW), _ref(info),
       ctypes.c_size_t(1), ctypes.c_size_t(1), ctypes.c_size_t(1), ctypes.c_size_t(1))
    if info.value < 0:                      # pragma: no cover - an argument error is a bug here
        raise ValueError(f"MB03XD: argument {-info.value} has an illegal value")
    if info.value > 0:
        raise np.linalg.LinAlgError(f"MB03XD: the periodic QR algorithm failed to converge "
                                    f"(INFO = {info.value}); use structured=False")
    lam = wr + 1j * wi
    # each returned eigenvalue stands for its pair (lambda, -lambda); on the axis -lambda is
    # the conjugate MB03XD leaves out
    return np.concatenate([lam, -lam]), "MB03XD"
