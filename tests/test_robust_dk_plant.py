"""The open-loop uncertain generalized plant of mu-synthesis against the Monte Carlo's M-Delta.

Reference: :func:`mgrs_design.robust.perturbed.closed_loop_lft` (the interconnection the
``mc`` certificate analyses) for the committed controller; the plant closed with it must be
the same system.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mgrs_design.artifact.io import read_design
from mgrs_design.synthesis.design import load_inputs
from mgrs_design.linsys import freqresp_arrays, lft
from mgrs_design.robust.dk_plant import uncertain_generalized_plant
from mgrs_design.robust.perturbed import closed_loop_lft
from mgrs_design.robust.uncertainty import load_uncertainty, parameter_space

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("loop", ["pitch", "roll_yaw"])
def test_plant_closed_with_the_design_is_the_monte_carlo_m_delta(loop):
    inp = load_inputs(loop, ROOT)
    space = parameter_space(loop, inp.mission, load_uncertainty(ROOT / "weights" /
                                                                "mission.toml"))
    K = read_design(ROOT / "designs" / f"{loop}.json").K.abcd()
    P = uncertain_generalized_plant(loop, inp.mission, inp.weights, space)
    ref = closed_loop_lft(loop, inp.mission, inp.weights, space, K)
    assert (P.n_delta, P.n_exogenous, P.n_performance) == (ref.n_delta, ref.n_exogenous,
                                                           ref.n_performance)
    np.testing.assert_array_equal(P.index, ref.index)
    assert len(P.blocks) == P.n_delta + 1 and P.blocks[-1].rows == P.n_exogenous
    cl = lft((P.A, P.B, P.C, P.D), K, n_control=P.ncon, n_measurement=P.nmeas)
    s = 1j * np.logspace(-5, 0, 6)
    ours = freqresp_arrays(*cl, s)
    theirs = freqresp_arrays(ref.A, ref.B, ref.C, ref.D, s)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9 * np.abs(theirs).max())


def test_a_pinned_parameter_has_no_channels():
    import dataclasses
    loop = "pitch"
    inp = load_inputs(loop, ROOT)
    unc = load_uncertainty(ROOT / "weights" / "mission.toml")
    space = parameter_space(loop, inp.mission, unc)
    pinned = parameter_space(loop, inp.mission, dataclasses.replace(
        unc, attitude=dataclasses.replace(unc.attitude, thruster_scale=(1.0, 1.0))))
    p = list(space.names).index("thruster_scale_x")
    full = uncertain_generalized_plant(loop, inp.mission, inp.weights, space)
    P = uncertain_generalized_plant(loop, inp.mission, inp.weights, pinned)
    assert p in full.index and p not in P.index
    # the noise scales sit at the specified levels, outside the box: never a Delta channel
    assert list(space.names).index("thruster_noise_scale") not in full.index
    assert P.n_delta == int(np.sum(full.index != p)) and len(P.blocks) == P.n_delta + 1


def _perturbed(P, delta, K):
    """``F_u(F_l(P, K), diag(delta[index]))`` on arrays (the closed loop at one parameter
    point), as a state-space quadruple."""
    from mgrs_design.linsys import upper_lft

    A, B, C, D = lft((P.A, P.B, P.C, P.D), K, n_control=P.ncon, n_measurement=P.nmeas)
    r, n = P.n_delta, A.shape[0]
    S = np.block([[D[:r, :r], C[:r], D[:r, r:]], [B[:, :r], A, B[:, r:]],
                  [D[r:, :r], C[r:], D[r:, r:]]])
    S = upper_lft(S, np.asarray(delta, dtype=float)[P.index], r)
    return S[:n, :n], S[:n, n:], S[n:, :n], S[n:, n:]


def test_reduced_plant_has_fewer_channels_and_the_same_perturbed_loops():
    loop = "roll_yaw"
    inp = load_inputs(loop, ROOT)
    space = parameter_space(loop, inp.mission, load_uncertainty(ROOT / "weights" /
                                                                "mission.toml"))
    K = read_design(ROOT / "designs" / f"{loop}.json").K.abcd()
    full = uncertain_generalized_plant(loop, inp.mission, inp.weights, space)
    red = uncertain_generalized_plant(loop, inp.mission, inp.weights, space, reduce=True)
    assert red.n_delta < full.n_delta and len(red.blocks) == red.n_delta + 1
    assert set(red.index) <= set(full.index) and np.all(np.diff(red.index) >= 0)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(3):
        delta = rng.uniform(-1.0, 1.0, len(space.names))
        for w in (0.0, 1e-3, 3e-2, 1.0):        # dense solves, as the certificate's check
            a, b = (S[2] @ np.linalg.solve(1j * w * np.eye(S[0].shape[0]) - S[0], S[1]) + S[3]
                    for S in (_perturbed(full, delta, K), _perturbed(red, delta, K)))
            worst = max(worst, np.linalg.norm(a - b, 2) / np.linalg.norm(a, 2))
    assert worst < 1e-9
