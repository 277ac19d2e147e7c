"""The uncertainty model, the perturbed plants and their LFT (M-Delta form)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mgrs_design.artifact.io import read_design
from mgrs_design.synthesis.design import load_inputs
from mgrs_design.errors import InputError
from mgrs_design.hinf.norm import linf_norm
from mgrs_design.synthesis.generalized_plant import generalized_plant
from mgrs_design.robust.parameter_lft import affine, constant
from mgrs_design.robust.perturbed import (closed_loop_lft, perturbed_closed_loop,
                                          perturbed_physical_plant, physical_lft)
from mgrs_design.robust.uncertainty import (load_uncertainty, parameter_space,
                                            truth_equivalent_stiffness)
from mgrs_design.sim.truth import tidal_gradient_lorf

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "weights" / "mission.toml"
LOOPS = ("drag_free", "pitch", "roll_yaw")


@pytest.fixture(scope="module")
def unc():
    return load_uncertainty(MISSION)


@pytest.fixture(scope="module")
def inputs():
    return {loop: load_inputs(loop, ROOT) for loop in LOOPS}


def test_stiffness_box_contains_the_simulator_truth_with_hill_terms(unc, inputs):
    """sim/truth.py: position gradient m^-1 K + G - Omega^2 with G = tidal_gradient_lorf(n)."""
    m = inputs["drag_free"].mission
    n = m.orbit.mean_motion_rad_s
    G = np.diag(tidal_gradient_lorf(n))
    k = np.add(m.stiffness.k_em_s2, m.stiffness.k_gg_s2)
    k_eq = k + G / m.masses.m_inv                   # eq. (21)'s K giving the truth's gradient
    np.testing.assert_allclose(truth_equivalent_stiffness(m), k_eq, rtol=1e-15)
    margin = 0.5 * k                                # the self-gravity/EM uncertainty of the file
    for (lo, hi), ke, d, kd in zip(unc.drag_free.stiffness_s2, k_eq, margin,
                                   m.stiffness.k_design_s2):
        assert lo <= ke - d and ke + d <= hi
        assert lo <= kd <= hi                       # and the design point
        assert lo <= 0.5e-6 and 1.5e-6 <= hi        # and the Sec. 6.2 box


@pytest.mark.parametrize("edit, key", [
    ('thruster_scale = [0.95, 1.05]', 'thruster_scale = [1.05, 0.95]'),
    ('inertia_scale = [0.7, 1.5]', 'inertia_scale = [0.7, "big"]'),
    ('doss_noise_scale = [0.5, 2.0]', 'doss_noise_scale = [0.5, 2.0]\nspare = 1'),
])
def test_uncertainty_loader_names_file_and_key(tmp_path, edit, key):
    text = MISSION.read_text()
    assert edit in text
    bad = tmp_path / "mission.toml"
    bad.write_text(text.replace(edit, key, 1))
    with pytest.raises(InputError) as exc:
        load_uncertainty(bad)
    msg = str(exc.value)
    assert str(bad) in msg and "[uncertainty." in msg


def test_uncertainty_table_missing_is_an_input_error(tmp_path):
    bad = tmp_path / "mission.toml"
    bad.write_text(MISSION.read_text().split("[uncertainty.drag_free]")[0])
    with pytest.raises(InputError, match="uncertainty"):
        load_uncertainty(bad)


def test_lft_algebra_matches_direct_arithmetic_zhou_doyle_glover():
    """Sum, product and inverse of LFTs (Zhou, Doyle, Glover 1996, Sec. 10.2) at random points."""
    rng = np.random.default_rng(7)
    X0, X1, X2 = (rng.standard_normal((3, 3)) for _ in range(3))
    Y0, Y1 = rng.standard_normal((3, 3)) + 4 * np.eye(3), rng.standard_normal((3, 3))
    X = affine(X0, [(0, X1), (1, X2)])
    Y = affine(Y0, [(1, Y1)])
    for _ in range(5):
        d = rng.uniform(-1, 1, 2)
        Xd, Yd = X0 + d[0] * X1 + d[1] * X2, Y0 + d[1] * Y1
        np.testing.assert_allclose(X(d), Xd, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose((X @ Y)(d), Xd @ Yd, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(Y.inv()(d), np.linalg.inv(Yd), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose((X - constant(Y0) @ X)(d), Xd - Y0 @ Xd, atol=1e-11)


@pytest.mark.parametrize("loop", LOOPS)
def test_lft_reproduces_the_perturbed_plant_at_random_points(loop, unc, inputs):
    """The M-Delta form against the plant built from mgrs_design.models (CasADi Jacobian for
    attitude), state-space data entry by entry, seeded random points of the box, to 1e-9."""
    m = inputs[loop].mission
    space = parameter_space(loop, m, unc)
    plft = physical_lft(loop, m, space)
    rng = np.random.default_rng(11)
    for _ in range(4):
        theta = space.lower + rng.random(len(space)) * (space.upper - space.lower)
        G = perturbed_physical_plant(loop, m, space, theta)
        S_ref = np.block([[G.A, G.B], [G.C, G.D]])
        S = plft.S(plft.coords.normalized(theta))
        assert S.shape == S_ref.shape
        assert np.max(np.abs(S - S_ref)) <= 1e-9 * np.max(np.abs(S_ref))


@pytest.mark.parametrize("loop", LOOPS)
def test_perturbed_plant_at_the_design_point_is_the_design_plant(loop, unc, inputs):
    """At the nominal parameters the perturbed closed loop has the artifact's gamma."""
    inp = inputs[loop]
    space = parameter_space(loop, inp.mission, unc)
    design = read_design(ROOT / "designs" / f"{loop}.json")
    N = perturbed_closed_loop(loop, inp.mission, inp.weights, space, design.K.abcd(),
                              space.nominal)
    gamma = linf_norm(N.A, N.B, N.C, N.D, rtol=1e-9)[0]
    P = generalized_plant(loop, inp.mission, inp.weights)
    Pd = design.P.abcd()
    np.testing.assert_allclose(np.asarray(P.A), Pd[0], rtol=0, atol=1e-12 * np.abs(Pd[0]).max())
    assert gamma == pytest.approx(design.gamma, rel=1e-6)


@pytest.mark.parametrize("loop", LOOPS)
def test_closed_loop_lft_matches_the_interconnected_perturbed_loop(loop, unc, inputs):
    """F_u(N_aug, Delta) against the closed loop of the directly built plant, entry by entry
    (same state coordinates: no balancing), at seeded random points, to 1e-9."""
    inp = inputs[loop]
    space = parameter_space(loop, inp.mission, unc)
    K = read_design(ROOT / "designs" / f"{loop}.json").K.abcd()
    cl = closed_loop_lft(loop, inp.mission, inp.weights, space, K, balance=False)
    rng = np.random.default_rng(5)
    for _ in range(2):
        theta = space.lower + rng.random(len(space)) * (space.upper - space.lower)
        N = perturbed_closed_loop(loop, inp.mission, inp.weights, space, K, theta)
        for X, Y in zip(cl.at(cl.coords.normalized(theta)), (N.A, N.B, N.C, N.D)):
            Y = np.asarray(Y)
            assert X.shape == Y.shape
            assert np.max(np.abs(X - Y), initial=0.0) <= 1e-9 * np.max(np.abs(Y), initial=0.0)


def test_balanced_closed_loop_lft_is_an_exact_similarity(unc, inputs):
    """Power-of-two state scaling: same Delta channels, same poles, same responses."""
    loop = "pitch"
    inp = inputs[loop]
    space = parameter_space(loop, inp.mission, unc)
    K = read_design(ROOT / "designs" / f"{loop}.json").K.abcd()
    raw = closed_loop_lft(loop, inp.mission, inp.weights, space, K, balance=False)
    bal = closed_loop_lft(loop, inp.mission, inp.weights, space, K)
    assert not np.array_equal(raw.A, bal.A)
    np.testing.assert_array_equal(raw.D, bal.D)
    d = np.random.default_rng(1).uniform(-1, 1, len(space))
    for w in (1e-3, 1e-1):
        H = [C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D
             for A, B, C, D in (raw.at(d), bal.at(d))]
        assert np.max(np.abs(H[0] - H[1])) <= 1e-8 * np.max(np.abs(H[1]))


def test_gravity_gradient_option_changes_only_the_position_rows(inputs):
    """eq. (20c) added to eq. (21) by keyword; default off leaves the design plant as it is."""
    inp = inputs["drag_free"]
    P0 = generalized_plant("drag_free", inp.mission, inp.weights)
    P1 = generalized_plant("drag_free", inp.mission, inp.weights, gravity_gradient=True)
    Pd = read_design(ROOT / "designs" / "drag_free.json").P.abcd()
    assert np.array_equal(np.asarray(P0.A), Pd[0])
    dA = np.asarray(P1.A) - np.asarray(P0.A)
    n = inp.mission.orbit.mean_motion_rad_s
    idx = [list(P0.state_labels).index(f"drag_free_{s}") for s in
           ("r_cx", "r_cy", "r_cz", "v_cx", "v_cy", "v_cz")]
    block = dA[np.ix_(idx[3:], idx[:3])]
    np.testing.assert_allclose(block, tidal_gradient_lorf(n), rtol=1e-12)
    dA[np.ix_(idx[3:], idx[:3])] = 0.0
    assert not np.any(dA)
    with pytest.raises(ValueError, match="drag-free loop only"):
        generalized_plant("pitch", inputs["pitch"].mission, inputs["pitch"].weights,
                          gravity_gradient=True)


@pytest.mark.parametrize("loop", LOOPS)
def test_noise_scales_sit_at_the_specification_and_their_ranges_are_kept_apart(loop, unc,
                                                                             inputs):
    """Robust performance is judged at the specified noise levels: each noise-scale parameter
    has a zero-width range at 1, and the mission file's range is kept for the noise margins."""
    space = parameter_space(loop, inputs[loop].mission, unc)
    noise = [n for n in space.names if n.endswith("noise_scale")]
    assert noise and set(space.noise_ranges) == set(noise)
    for n in noise:
        i = space.names.index(n)
        assert space.lower[i] == space.upper[i] == space.nominal[i] == 1.0
    table = unc.drag_free if loop == "drag_free" else unc.attitude
    assert space.noise_ranges["thruster_noise_scale"] == tuple(table.thruster_noise_scale)
