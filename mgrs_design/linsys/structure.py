"""Structural reduction of a realization by the exact zero pattern of its matrices."""

from __future__ import annotations

import numpy as np

from .arrays import as_arrays

__all__ = ["structural_block"]


def structural_block(sys, outputs, inputs):
    """The ``(outputs, inputs)`` block of a realization without its structurally dead states.

    Keeps the states reachable from the selected inputs and those seen by the selected outputs
    through the *exact* zero pattern of ``(A, B, C)`` (a graph search, no tolerance): e.g. the
    noise-to-measurement block of a generalized plant reduces to the noise weight, instead of
    carrying the plant's undamped modes as uncontrollable states.

    Parameters
    ----------
    sys : StateSpace or (A, B, C, D)
    outputs, inputs : sequence of int
        Row and column indices.

    Returns
    -------
    tuple of ndarray
        ``(A, B, C, D)`` of the reduced block.
    """
    A, B, C, D = as_arrays(sys)
    B, C, D = B[:, list(inputs)], C[list(outputs)], D[np.ix_(list(outputs), list(inputs))]
    adj = A != 0                                   # adj[i, j]: x_j drives x_i
    reach = np.any(B != 0, axis=1)
    front = reach.copy()
    while np.any(front):                           # at most n passes: each adds a state
        front = np.any(adj[:, front], axis=1) & ~reach
        reach |= front
    seen = np.any(C != 0, axis=0)
    front = seen.copy()
    while np.any(front):
        front = np.any(adj[front, :], axis=0) & ~seen
        seen |= front
    keep = np.nonzero(reach & seen)[0]
    return A[np.ix_(keep, keep)], B[keep], C[:, keep], D
