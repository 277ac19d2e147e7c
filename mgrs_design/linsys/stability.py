"""Stability of a state matrix: spectral abscissa / radius and the strict test with a margin."""

from __future__ import annotations

import numpy as np

__all__ = ["spectral_abscissa", "is_stable"]


def _discrete(dt) -> bool:
    return not (dt is None or dt is False or dt == 0)


def spectral_abscissa(A, dt=None) -> float:
    """``max Re(lambda)`` (continuous, ``dt`` None or 0) or ``max |lambda|`` (discrete).

    An empty ``A`` gives ``-inf`` (continuous) or ``0`` (discrete); non-finite eigenvalues
    give ``inf``.

    Examples
    --------
    >>> spectral_abscissa([[-2.0, 1.0], [0.0, -3.0]])
    -2.0
    >>> spectral_abscissa([[0.5]], dt=0.1)
    0.5
    """
    A = np.atleast_2d(np.asarray(A, dtype=float)) if np.size(A) else np.zeros((0, 0))
    if A.shape[0] == 0:
        return 0.0 if _discrete(dt) else -np.inf
    if not np.all(np.isfinite(A)):
        return np.inf
    eig = np.linalg.eigvals(A)
    if not np.all(np.isfinite(eig)):
        return np.inf
    return float(np.max(np.abs(eig))) if _discrete(dt) else float(np.max(eig.real))


def is_stable(A, dt=None, *, margin: float = 0.0, rtol: float = 0.0) -> bool:
    """Asymptotic stability of ``x' = A x`` (``dt`` None or 0) or ``x[k+1] = A x[k]``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    dt : float, bool or None
        Sampling time; ``None``, ``False`` or ``0`` for continuous time.
    margin : float
        Absolute distance to the boundary: continuous time needs ``Re(lambda) < -margin``
        (1/s), discrete time ``|lambda| < 1 - margin``.
    rtol : float
        Relative margin: continuous time also needs ``Re(lambda) < -rtol * |lambda|`` (a
        minimum damping ratio), discrete time ``|lambda| < 1 - rtol``.
        With both 0 (the default) the test is the plain strict one.

    Returns
    -------
    bool
        ``True`` when every eigenvalue passes (an empty ``A`` is stable).

    Examples
    --------
    >>> is_stable([[-1.0]]), is_stable([[0.0]]), is_stable([[0.9]], dt=1.0, margin=0.2)
    (True, False, False)
    """
    if margin < 0 or rtol < 0:
        raise ValueError(f"is_stable: margin and rtol must be >= 0, found {margin!r}, {rtol!r}")
    A = np.atleast_2d(np.asarray(A, dtype=float)) if np.size(A) else np.zeros((0, 0))
    if A.size == 0:
        return True
    if not np.all(np.isfinite(A)):
        return False
    lam = np.linalg.eigvals(A)
    if not np.all(np.isfinite(lam)):
        return False
    if _discrete(dt):
        return bool(np.all(np.abs(lam) < 1.0 - max(margin, rtol)))
    return bool(np.all(lam.real < -margin) and np.all(lam.real < -rtol * np.abs(lam)))
