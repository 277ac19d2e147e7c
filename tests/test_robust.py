"""Batched Monte Carlo engine (issue 6): every number checked against an independent source.

Sources: eq. (21) as implemented by :func:`mgrs_design.models.drag_free_matrices`, the
python-control interconnect and ``StateSpace.lft``, SLICOT AB13DD through ``control.linfnorm``,
dense frequency sweeps by direct solves, and ``numpy.linalg.eigvals`` of rebuilt closed loops.
"""

from __future__ import annotations

import numpy as np
import pytest

from mgrs_design.design import load_inputs
from mgrs_design.artifact.io import read_design
from mgrs_design.errors import InputError
from mgrs_design.models import drag_free_matrices
from mgrs_design.robust import montecarlo as mc
from mgrs_design.robust.executors import chunk_bounds, run_chunks, single_thread_blas


@pytest.fixture(scope="module")
def setup():
    inp = load_inputs("drag_free")
    design = read_design("designs/drag_free.json")
    fam = mc.family_from_design(design, inp.mission, inp.weights)
    return inp, design, fam, mc.box_from_mission(inp.mission)


def _rebuilt_closed_loop(inp, design, theta):
    """N(theta) closed by python-control from the interconnect (independent of the engine)."""
    from mgrs_design.interconnect import drag_free_generalized_plant

    P = drag_free_generalized_plant(inp.mission, inp.weights, omega=theta[0:3],
                                    omega_dot=theta[3:6], stiffness=theta[6:9])
    return P.lft(design.K.to_statespace(), design.n_control, design.n_measurement)


def _sigma_dense(sys, w):
    A, B, C, D = (np.asarray(getattr(sys, k), dtype=float) for k in "ABCD")
    n = A.shape[0]
    R = np.linalg.solve(1j * w[:, None, None] * np.eye(n) - A,
                        np.broadcast_to(B.astype(complex), (w.size,) + B.shape))
    return np.linalg.svd(C @ R + D, compute_uv=False)[:, 0]


def test_eq21_plant_rows_match_models_drag_free_matrices(rng):
    m_inv = 1.0007
    th = rng.uniform(-5e-3, 5e-3, (5, 9))
    th[:, 6:] = rng.uniform(0.5e-6, 1.5e-6, (5, 3))
    rows = mc._plant_rows(th[:, 0:3], th[:, 3:6], th[:, 6:9], m_inv)
    for i in range(5):
        A, *_ = drag_free_matrices(th[i, 0:3], th[i, 3:6], th[i, 6:9], m_inv)
        np.testing.assert_allclose(rows[i], A[3:, :], rtol=0, atol=1e-15 * np.abs(A).max())


def test_closed_loop_matches_python_control_lft(setup):
    inp, design, fam, box = setup
    part = (design.n_exogenous, design.n_performance, design.n_control, design.n_measurement)
    A, B, C, D = mc.closed_loop(design.P.abcd(), part, design.K.abcd())
    ref = design.P.to_statespace().lft(design.K.to_statespace(), 3, 3)
    w = np.logspace(-5, 1, 7)
    ours = _sigma_dense(type("S", (), {"A": A, "B": B, "C": C, "D": D}), w)
    np.testing.assert_allclose(ours, _sigma_dense(ref, w), rtol=1e-9)


def test_woodbury_response_matches_rebuilt_interconnect(setup, rng):
    """N(theta, jw) of the engine (nominal resolvent + 3x3 Woodbury solve) equals the closed
    loop rebuilt by python-control at the perturbed parameters."""
    inp, design, fam, box = setup
    smp = mc.draw_samples(box, 2, 7)
    dA = mc.plant_perturbation(fam, smp.omega, smp.omega_dot, smp.stiffness) * fam.gain
    k = np.arange(0, fam.grid.size, 97)
    N = mc._lft(tuple(x[k] for x in fam.grid_data), dA[:, None])
    for i in range(2):
        ref = _rebuilt_closed_loop(inp, design, smp.theta[i])
        s_ref = _sigma_dense(ref, fam.grid[k])
        s = np.linalg.svd(N[i], compute_uv=False)[:, 0]
        np.testing.assert_allclose(s, s_ref, rtol=1e-7)


def test_certified_norm_matches_slycot_ab13dd_on_20_samples(setup):
    """Acceptance: on 20 samples the certified norm matches control.linfnorm (SLICOT AB13DD)
    on a closed loop rebuilt with python-control, within 1e-3."""
    inp, design, fam, box = setup
    smp = mc.draw_samples(box, 20, 0)
    with single_thread_blas():
        res = mc.evaluate(fam, smp)
    stable, ref = mc.reference_evaluate(inp.mission, inp.weights, design.K.abcd(), smp)
    assert np.array_equal(stable, res.stable)
    np.testing.assert_allclose(res.hinf, ref, rtol=1e-3)
    # and the bracket is honest: lower <= AB13DD value <= certified upper bound
    assert np.all(res.hinf_lower <= ref * (1 + 1e-7))
    assert np.all(ref <= res.hinf * (1 + 1e-7))


def test_certified_bracket_contains_dense_sweep_maximum(setup):
    inp, design, fam, box = setup
    smp = mc.draw_samples(box, 2, 3)
    res = mc.evaluate(fam, smp)
    w = np.concatenate([[0.0], np.logspace(-6, 2, 3000)])
    for i in range(2):
        s = _sigma_dense(_rebuilt_closed_loop(inp, design, smp.theta[i]), w)
        assert s.max() <= res.hinf[i] * (1 + 1e-9)
        assert res.hinf_lower[i] >= s.max() * (1 - 1e-3)


def test_unstable_sample_is_reported_as_rebuilt_poles_say(setup):
    """A stiffness far outside the box (10 s^-2) destabilizes the loop; the verdict must agree
    with numpy.linalg.eigvals of the closed loop rebuilt by python-control."""
    inp, design, fam, box = setup
    th = np.concatenate([box.centre[:6], [10.0, 1e-6, 1e-6]])
    res = mc.evaluate(fam, mc.Samples.from_theta(th))
    poles = np.linalg.eigvals(np.asarray(_rebuilt_closed_loop(inp, design, th).A))
    assert bool(res.stable[0]) == bool(np.all(poles.real < 0))
    assert not res.stable[0] and np.isinf(res.hinf[0])
    np.testing.assert_allclose(res.spectral_abscissa[0], poles.real.max(), rtol=1e-6)


def test_sample_stream_does_not_depend_on_count_or_chunks(setup):
    inp, design, fam, box = setup
    a = mc.draw_samples(box, 30, 5)
    b = mc.draw_samples(box, 7, 5)
    assert np.array_equal(a.theta[:7], b.theta)
    lo, hi = box.lower, box.upper
    assert np.all((a.theta >= lo) & (a.theta <= hi))
    whole = run_chunks(fam, a[:12], chunk_size=12, progress=False)
    split = run_chunks(fam, a[:12], chunk_size=5, progress=False)
    for f in mc.SampleResults.FIELDS:
        assert np.array_equal(getattr(whole, f), getattr(split, f), equal_nan=True)
    assert chunk_bounds(12, 5) == [(0, 5), (5, 10), (10, 12)]


@pytest.mark.parametrize("count", [0, -3, 2.5, True])
def test_sample_count_must_be_positive_integer(setup, count):
    with pytest.raises(InputError, match="--samples"):
        mc.draw_samples(setup[3], count, 0)


def test_inverted_stiffness_range_is_refused():
    with pytest.raises(InputError, match="stiffness_s2"):
        mc.ParameterBox((1e-3, 0.0, 0.0), 4e-3, 4e-3, (1.5e-6, 0.5e-6), "weights/mission.toml")
    with pytest.raises(InputError, match="omega_deviation"):
        mc.ParameterBox((1e-3, 0.0, 0.0), -1e-3, 4e-3, (0.5e-6, 1.5e-6))


def test_summary_keys_and_values(setup):
    inp, design, fam, box = setup
    smp = mc.draw_samples(box, 6, 1)
    res = mc.evaluate(fam, smp)
    s = mc.summarize(smp, res, seed=1, box=box, rtol=1e-4)
    for key in ("samples", "seed", "stable", "max_hinf", "quantiles", "worst_case", "ranges"):
        assert key in s
    assert set(s["quantiles"]) == {"p50", "p95", "p99"}
    assert set(s["worst_case"]) >= {"omega", "omega_dot", "stiffness", "hinf"}
    assert s["max_hinf"] == pytest.approx(float(res.hinf.max()), rel=0, abs=0)
    assert s["worst_case"]["hinf"] == s["max_hinf"]
    assert s["quantiles"]["p50"] == pytest.approx(float(np.quantile(res.hinf, 0.5)))
