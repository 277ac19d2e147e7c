"""Ordered real Schur form with the Ctrl-C of the sort callback deferred.

``scipy.linalg.schur(..., sort=...)`` calls LAPACK ``dgees`` with the selection as a Python
callback. A Ctrl-C that lands while the callback runs raises inside code called from Fortran:
f2py then prints ``capi_return is NULL`` and ``Call-back cb_dselect_in_gees__user__routines
failed.`` to stderr before the ``KeyboardInterrupt`` propagates, so the command's one-line
"interrupted" message gains two lines of noise. :func:`ordered_schur` blocks SIGINT and SIGTERM
for the call (milliseconds for the matrices here): the signal is delivered right after it, in
ordinary Python code.
"""

from __future__ import annotations

import signal
import threading

import scipy.linalg as sla

__all__ = ["ordered_schur"]


def ordered_schur(M, select):
    """``scipy.linalg.schur(M, output="real", sort=select)`` with SIGINT and SIGTERM deferred.

    Parameters
    ----------
    M : ndarray
        Real square matrix.
    select : callable
        ``select(re, im) -> bool``: the eigenvalues to move to the leading block.

    Returns
    -------
    T, Z, sdim
        As :func:`scipy.linalg.schur`.
    """
    if threading.current_thread() is not threading.main_thread():
        return sla.schur(M, output="real", sort=select)
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        return sla.schur(M, output="real", sort=select)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
