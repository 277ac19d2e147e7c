"""Requirement gates of the validation simulator and the mutations each must refuse.

Short runs (0.25 h) on the committed designs: the mutated sources exceed their requirement
several-fold (doss x10: about 12x the eq. 18 bound; thruster x10: about 1.9x; f_dp x3: 2x the
acceleration bound), far beyond the log-binned estimator's spread at 0.25 h, so the gates'
verdicts are not a matter of chance. Thruster noise reaches the residual acceleration only
through the stiffness (``f_dp + K r_c``, Sec. 6.2): the factor at which it fails the
acceleration gate is derived from the closed-loop noise budget (``budget_projection``), not
assumed. The truth file's loader and the scalar coupling are checked against their references
here as well.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from mgrs_design.cli import main
from mgrs_design.sim.summary import GATE_NAMES

ROOT = Path(__file__).resolve().parents[1]
HOURS = "0.25"


def _designs_present():
    return all((ROOT / "designs" / f"{loop}.json").exists()
               for loop in ("drag_free", "pitch", "roll_yaw"))


def _simulate(capsys, tmp_path, *extra, hours=HOURS):
    code = main(["simulate", "--hours", hours, "--seed", "1", "--out", str(tmp_path / "out"),
                 "--json", "--no-figures", *extra])
    return code, json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def nominal(tmp_path_factory):
    if not _designs_present():
        pytest.fail("designs/*.json missing: run make designs first")
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["simulate", "--hours", HOURS, "--seed", "1", "--out",
                     str(tmp_path_factory.mktemp("nominal")), "--json", "--no-figures"])
    return code, json.loads(buf.getvalue())


def test_sec7_nominal_design_passes_every_gate(nominal):
    """The committed designs pass all five gates on the independent truth, and the summary
    carries the gate table and counts of the JSON interface."""
    code, s = nominal
    assert code == 0 and s["passed"] is True and s["failed_gates"] == []
    assert set(s["gates"]) == set(GATE_NAMES)
    for g in s["gates"].values():
        assert {"value", "requirement", "passed", "frequency_hz"} <= set(g)
    assert s["allocation_steps"] == 9000 and s["infeasible_steps"] == 0
    assert 0.0 <= s["false_fail_probability"] < 0.1      # 0.25 h: few dof at 0.01 Hz
    assert s["gates"]["rc_asd"]["requirement"] == 1e-7               # eq. (18)
    assert s["gates"]["attitude_rate"]["requirement"] == 100e-6      # eq. (27)


@pytest.mark.parametrize("source, gate", [("doss", "rc_asd"), ("thruster", "rc_asd"),
                                          ("direct", "residual_acceleration")])
def test_sec7_louder_truth_noise_fails_the_named_gate(capsys, tmp_path, nominal, source, gate):
    """Truth DOSS noise x10 and thruster noise x10 break eq. (18); f_dp x3 breaks the 1e-12
    acceleration bound (thruster noise reaches the acceleration only through K r_c, with K
    ~7e-7 s^-2, so the r_c gate refuses it first; the factor that fails the acceleration gate
    is derived from the budget in the next test). DOSS x10 also drives the allocator into
    its (slow, HiGHS) fallback on ~15 % of the steps, so it runs 0.1 h: still 12x the bound."""
    factor = "3" if source == "direct" else "10"
    code, s = _simulate(capsys, tmp_path, "--noise-scale", f"{source}={factor}",
                        hours="0.1" if source == "doss" else HOURS)
    assert code == 1 and s["passed"] is False
    assert s["gates"][gate]["passed"] is False and gate in s["failed_gates"]
    assert s["gates"][gate]["value"] > s["gates"][gate]["requirement"]
    assert s["noise_scale"] == {source: float(factor)}
    assert nominal[1]["gates"][gate]["passed"] is True


def test_nominal_run_reports_each_environment_model_with_version_and_inputs(nominal):
    from importlib.metadata import version

    env = nominal[1]["environment"]
    assert env["model"] == "nrlmsis" and env["epoch_utc"] == "2024-12-21T00:00:00"
    assert env["density"]["version"] == version("pymsis")
    assert env["magnetic_field"]["version"] == version("ppigrf")
    assert set(env["density"]["inputs"]) == {"f107_sfu", "f107a_sfu", "ap"}


def test_paper_eq17_18_thruster_noise_fails_acceleration_at_the_budget_factor(
        capsys, tmp_path, mission, nominal):
    """Thruster noise reaches the residual acceleration ``f_dp + K r_c`` (the equation after
    eq. 17) only through ``K r_c``: the closed-loop budget projection of the truth gives the
    factor at which it fails the 1e-12 gate, and a simulation at that factor (rounded up to a
    multiple of ten) fails the named gate. x10 fails eq. (18) (the test
    above) but cannot fail the acceleration: the projection keeps it well under the bound.
    Both sides of the line: the factor sized to fail is within 3 dB of the projected
    threshold, and at the largest factor whose chance of a false failure is at most 1 %
    (the chi-square union bound over the in-band bins and axes) the gate passes."""
    import math

    from mgrs_design.sim import budget as B
    from mgrs_design.sim.design_reader import load_allocator, load_controllers
    from mgrs_design.sim.runner import SimOptions, true_configuration
    from mgrs_design.sim.spectra import band_mask, welch_layout
    from mgrs_design.sim.truth_config import load_truth

    seed, opt = 1, SimOptions(hours=float(HOURS))
    truth = load_truth(ROOT / "weights" / "truth.toml")
    ctrls = load_controllers(ROOT / "designs", mission, root=ROOT)
    cfg, _, geom = load_allocator(mission, ROOT / "weights" / "thrusters.toml", 0.1)
    A_true = true_configuration(geom.positions, geom.plumes, geom.center_of_mass_m, truth,
                                np.random.default_rng([seed, 1]))     # as simulate draws it
    fs = 1.0 / ctrls["drag_free"].dt
    n = int(round(opt.hours * 3600.0 * fs))
    k0 = int(opt.settle_fraction * n)
    # the projection on the gate's own estimator: three Welch segments of the settled record,
    # 50 % overlap, log bins per decade of the gate
    nperseg, _ = welch_layout(n - k0, opt.welch_segments)
    est = B.BudgetEstimator(fs, segment_s=nperseg / fs, per_decade=opt.logbins_per_decade)
    assert est.layout(n - k0)[0] == nperseg and est.layout(n - k0)[2] == opt.welch_segments
    proj = B.project(mission, truth, ctrls, cfg.matrix, A_true, est, n, settle_index=k0)
    band = mission.requirements.band_hz
    req = {"rc": mission.requirements.control_error_m_rthz,
           "residual": mission.requirements.residual_acceleration_m_s2_rthz}
    nu = est.dof(n - k0, proj["counts"][band_mask(proj["f_hz"], band)])
    acc = B.factor_to_fail(proj, "thruster", "residual", req["residual"], band, dof=nu)
    rc = B.factor_to_fail(proj, "thruster", "rc", req["rc"], band)
    # eq. (17)-(18): with K <= 1e-6 s^-2 an r_c within 1e-7 m/rtHz keeps K r_c <= 1e-13; x10
    # thruster noise fails eq. (18) first and stays under the acceleration bound
    assert rc["threshold"] < 10.0 < acc["threshold"]
    assert B.projected_ratio(proj, "thruster", "residual", req["residual"], band, 10.0) < 1.0
    assert acc["miss_probability_at_sized"] <= 0.01
    assert acc["threshold"] <= acc["sized"] <= math.sqrt(2.0) * acc["threshold"]   # 3 dB
    # the passing side, sized here from the projected shares with SciPy's chi-square
    from scipy.stats import chi2
    mask = band_mask(proj["f_hz"], band)
    p_s = proj["thruster"]["residual"][mask] ** 2
    p_o = sum(proj[k]["residual"][mask] ** 2 for k in B.SOURCES if k != "thruster")
    dof = np.asarray(nu, dtype=float).reshape(-1, 1)

    def false_fail(F):
        return float(chi2.sf(dof * req["residual"] ** 2 / (p_o + F * F * p_s), dof).sum())
    lo, hi = 0.0, acc["threshold"]
    for _ in range(60):                  # bisection to 1e-18 of the threshold
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if false_fail(mid) <= 0.01 else (lo, mid)
    if lo > 1.0:
        code, s = _simulate(capsys, tmp_path, "--noise-scale", f"thruster={lo:.6g}")
        assert s["gates"]["residual_acceleration"]["passed"] is True
    factor = 10 * math.ceil(acc["sized"] / 10.0)
    code, s = _simulate(capsys, tmp_path, "--noise-scale", f"thruster={factor}")
    assert code == 1 and s["noise_scale"] == {"thruster": float(factor)}
    g = s["gates"]["residual_acceleration"]
    assert g["passed"] is False and "residual_acceleration" in s["failed_gates"]
    assert g["value"] > g["requirement"]
    assert nominal[1]["gates"]["residual_acceleration"]["passed"] is True


def test_sec7_quartered_drag_free_gain_fails_rc_gate(capsys, tmp_path, mission, nominal):
    """A drag-free controller artifact with its gain quartered (C and D x 0.25, written back by
    the artifact layer so that its checks and digests hold) fails eq. (18)."""
    from mgrs_design.artifact import write_design
    bad = tmp_path / "designs"
    shutil.copytree(ROOT / "designs", bad)
    p = bad / "drag_free.json"
    doc = json.loads(p.read_text())
    d = doc["controller"]["discrete"]
    d["C"] = [[0.25 * v for v in row] for row in d["C"]]
    d["D"] = [[0.25 * v for v in row] for row in d["D"]]
    write_design(p, doc, mission=mission)
    # the set stays consistent: header regenerated from the new JSON, manifest resealed
    from mgrs_design.artifact import read_design, write_header
    from mgrs_design.artifact.outputset import MANIFEST_NAME, manifest_text
    write_header(bad / "drag_free.h", read_design(p))
    files = {q.name: q.read_bytes() for q in sorted(bad.iterdir())
             if q.is_file() and q.suffix in (".json", ".h")}
    (bad / MANIFEST_NAME).write_text(manifest_text(files))
    code, s = _simulate(capsys, tmp_path, "--designs", str(bad))
    assert code == 1 and s["gates"]["rc_asd"]["passed"] is False
    assert "rc_asd" in s["failed_gates"]


def test_sec7_spectral_gate_names_bin_and_refuses_a_line():
    """A sinusoid above the bound at 0.2 Hz in white noise below it fails the gate at that
    frequency's log bin; the same noise alone passes with a small false-failure probability
    (chi-square of the log bin's Welch dof, plug-in)."""
    from mgrs_design.sim.summary import spectral_gate
    rng = np.random.default_rng(5)
    fs, n = 10.0, 36000
    x = rng.standard_normal((n, 3)) * 0.3 * np.sqrt(fs / 2)          # ASD 0.3
    ok = spectral_gate(x, fs, 1.0, (0.01, 1.0), segments=3, per_decade=10)
    assert ok["passed"] and ok["false_fail_probability"] < 1e-6
    assert ok["value"] == pytest.approx(0.3, rel=0.3)
    t = np.arange(n) / fs
    y = x.copy()
    y[:, 1] += 0.5 * np.sin(2 * np.pi * 0.2 * t)
    bad = spectral_gate(y, fs, 1.0, (0.01, 1.0), segments=3, per_decade=10)
    assert not bad["passed"] and bad["axis"] == 1
    assert 10 ** -0.05 * 0.2 <= bad["frequency_hz"] <= 10 ** 0.05 * 0.2


@pytest.mark.parametrize("edit, key", [
    (lambda s: s.replace("corner_hz = 0.005", "corner_hz = -1"), "[thruster_noise] corner_hz"),
    (lambda s: s.replace("[doss]", "[doss]\nlevel = 3"), "[doss] level"),
    (lambda s: s.replace("eclipse_season = true", "eclipse_season = 1"),
     "[radiation] eclipse_season"),
    (lambda s: s.replace('model = "nrlmsis"', 'model = "jacchia"'), "[environment] model"),
    (lambda s: s.replace('epoch = "2024-12-21T00:00:00"', 'epoch = "2040-01-01"'),
     "[environment] epoch"),
    (lambda s: s.replace("f107_sfu = 190.0", "f107_sfu = 1900.0"), "[environment] f107_sfu"),
])
def test_truth_file_bad_value_exits_2_with_one_line(capsys, tmp_path, edit, key):
    bad = tmp_path / "truth.toml"
    bad.write_text(edit((ROOT / "weights" / "truth.toml").read_text()))
    code = main(["simulate", "--hours", HOURS, "--truth", str(bad), "--out",
                 str(tmp_path / "o"), "--no-figures"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and key in err and str(bad) in err


def test_noise_scale_bad_source_exits_2(capsys, tmp_path):
    code = main(["simulate", "--hours", HOURS, "--noise-scale", "wind=2", "--out",
                 str(tmp_path / "o"), "--no-figures"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "--noise-scale" in err and "wind=2" in err


def test_paper_eq19_20_scalar_coupling_matches_vectorized(rng):
    """The loop's scalar coupling equals eq. (19)-(20) built from the vectorized truth
    functions (DCM, eq. 5a/7 angular acceleration, tidal gradient)."""
    from mgrs_design.sim.truth import (TranslationCoupling, attitude_omega_dot, body_rate,
                                       dcm_body_from_lorf, skew3, tidal_gradient_lorf)
    n, J, r_eq = 1.07e-3, np.array([5.25, 5.51, 5.38]), np.array([0.015, 0.002, -0.001])
    cpl = TranslationCoupling(n, J, r_eq)
    for _ in range(5):
        s = rng.normal(scale=[0.3, 0.3, 0.3, 1e-3, 1e-3, 1e-3])
        tq, r, v, f = (rng.normal(size=3) * sc for sc in (1e-5, 1e-6, 1e-7, 1e-5))
        a, fb = cpl(s.tolist(), tq.tolist(), r.tolist(), v.tolist(), f.tolist())
        R = dcm_body_from_lorf(s[0], s[1], s[2])
        om, omd = body_rate(s, n), attitude_omega_dot(s, tq, n, J)
        T0 = tidal_gradient_lorf(n)
        Tb = R @ T0 @ R.T
        W, Wd, W0 = skew3(om), skew3(omd), skew3(np.array([n, 0.0, 0.0]))
        ref = ((-Wd - (W @ W - W0 @ W0) + (Tb - T0)) @ r - 2 * (W - W0) @ v
               - (np.cross(omd, r_eq) + np.cross(om, np.cross(om, r_eq))) + Tb @ r_eq)
        scale = np.abs(ref).max()
        np.testing.assert_allclose(a, ref, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(fb, R @ f, rtol=1e-13, atol=0)


def test_truth_eclipse_switches_srp_off_and_on_once_per_orbit():
    """Eclipse season: the shadow function is 0 in umbra, 1 in sunlight, crosses penumbra in
    ``penumbra_s`` twice per orbit, umbra share ``eclipse_fraction`` (Montenbruck & Gill)."""
    from mgrs_design.sim.environment import TruthEnvironment
    from mgrs_design.sim.truth_config import load_truth
    truth = load_truth()
    env = TruthEnvironment(truth)
    n = 1.07e-3
    period = 2 * np.pi / n
    t = np.arange(0.0, period, 0.5)
    nu = env.shadow(t, n)
    assert nu.min() == 0.0 and nu.max() == 1.0
    assert np.mean(nu == 0.0) == pytest.approx(truth.eclipse_fraction - n * truth.penumbra_s
                                               / (2 * np.pi), abs=1e-3)
    partial = (nu > 0) & (nu < 1)
    assert np.sum(partial) * 0.5 == pytest.approx(2 * truth.penumbra_s, abs=2.0)
    edges = np.count_nonzero(np.diff((nu > 0.5).astype(int)) != 0)
    assert edges == 2
    srp = env.forces_lorf(t, n)[:, 0] - env._drag(t, n)[0][:, 0]
    np.testing.assert_allclose(srp, truth.srp_n * nu, rtol=1e-12, atol=1e-15 * truth.srp_n)


def test_truth_thruster_errors_statistics(rng):
    """The true configuration matrix: nominal with zero errors; with errors, each column's force
    norm is its scale factor and its direction is tilted by the drawn angles (App. 11.2)."""
    from dataclasses import replace

    from mgrs_design.sim.runner import true_configuration
    from mgrs_design.sim.truth_config import load_truth
    from mgrs_design.thrusters.geometry import configuration_matrix, load_geometry
    geom = load_geometry()
    truth = load_truth()
    A0 = configuration_matrix(geom)
    exact = true_configuration(geom.positions, geom.plumes, geom.center_of_mass_m,
                               replace(truth, scale_factor_sigma=0.0,
                                       misalignment_sigma_rad=0.0), rng)
    np.testing.assert_allclose(exact, A0, rtol=0, atol=1e-15)
    big = replace(truth, scale_factor_sigma=0.05, misalignment_sigma_rad=0.02)
    tilts, scales = [], []
    for seed in range(200):
        A = true_configuration(geom.positions, geom.plumes, geom.center_of_mass_m, big,
                               np.random.default_rng(seed))
        F, F0 = A[:3], A0[:3]
        s = np.linalg.norm(F, axis=0)
        scales.append(s)
        tilts.append(np.arccos(np.clip(np.sum(F * F0, axis=0) / s, -1, 1)))
    scales, tilts = np.concatenate(scales), np.concatenate(tilts)
    n = scales.size
    assert abs(np.mean(scales) - 1.0) < 4 * 0.05 / np.sqrt(n)
    assert np.std(scales) == pytest.approx(0.05, rel=0.1)
    # the tilt of two independent N(0, s) small angles is Rayleigh: mean s sqrt(pi / 2)
    assert np.mean(tilts) == pytest.approx(0.02 * np.sqrt(np.pi / 2), rel=0.1)


def test_truth_noise_shape_has_its_low_frequency_rise(rng):
    """The truth's coloured noise has the ASD of ``corner_rise_asd``: flat floor above the
    corner, f^-exponent below it (Welch estimate, averaged over log bins)."""
    from mgrs_design.sim import noise
    from mgrs_design.sim.spectra import log_binned_asd, welch_asd
    fs, n = 10.0, 2 ** 18
    target = noise.corner_rise_asd(1e-7, 5e-3, 1.0)
    x = noise.shaped(rng, n, fs, target, 4)
    f, asd = welch_asd(x, fs, segments=16)
    fc, lb, counts, _ = log_binned_asd(f, np.sqrt(np.mean(asd ** 2, axis=1)), per_decade=5)
    keep = (fc > 1e-3) & (fc < 2.0)
    np.testing.assert_allclose(lb[keep], target(fc[keep]), rtol=0.25)
    assert target(np.array([5e-4]))[0] == pytest.approx(1e-7 * np.sqrt(1 + 100.0), rel=1e-12)
