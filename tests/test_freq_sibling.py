"""``FrequencyEvaluator.sibling``: S_o and T_o evaluated from one solve per grid frequency.

Reference: a separate ``FrequencyEvaluator`` of each system (the evaluator the analysis used
before sharing): the shared evaluation must give the same values bit for bit, on both the
Hessenberg path (forced with ``rtol=0``; three identical lightly damped axes) and the
eigen-decomposition path (seeded random stable system).
"""

from __future__ import annotations

import numpy as np
import pytest

from mgrs_design.linsys import FrequencyEvaluator


def _systems(A, rng, p=3, m=3):
    n = A.shape[0]
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    D = rng.standard_normal((p, m))
    return (A, B, C, D), (A, B, -C, np.eye(p) - D)


def _three_axes():
    """Three identical lightly damped axes (repeated poles, as the drag-free loop has)."""
    return np.kron(np.eye(3), np.array([[0.0, 1.0], [-1e-6, -2e-3]]))


@pytest.mark.parametrize("kind", ["hessenberg", "eig"])
def test_sibling_equals_a_separate_evaluator_bit_for_bit(kind, rng):
    if kind == "hessenberg":
        A = _three_axes()
    else:
        A = rng.standard_normal((6, 6)) - 8.0 * np.eye(6)
    S, T = _systems(A, rng)
    f = np.logspace(-6, 1, 700)
    evS = FrequencyEvaluator(S, rtol=0.0 if kind == "hessenberg" else 1e-8)
    assert evS.method == kind
    evT = evS.sibling(T)
    alone = FrequencyEvaluator(T, rtol=0.0 if kind == "hessenberg" else 1e-8)
    for grid in (f, f[:1], f):                 # the grid, one point, the grid again (memo)
        assert np.array_equal(evS(grid), FrequencyEvaluator(
            S, rtol=0.0 if kind == "hessenberg" else 1e-8)(grid))
        assert np.array_equal(evT(grid), alone(grid))
        assert np.array_equal(evT.sigma_max(grid), alone.sigma_max(grid))


def test_sibling_refuses_another_state_matrix(rng):
    A = rng.standard_normal((4, 4)) - 5.0 * np.eye(4)
    S, T = _systems(A, rng)
    ev = FrequencyEvaluator(S)
    with pytest.raises(ValueError, match="same A and B"):
        ev.sibling((A + 1e-3, T[1], T[2], T[3]))
