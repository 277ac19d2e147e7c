"""The design pipeline and ``mgrs-design design``.

One module-scoped run designs all three loops into a scratch copy of the repository's input
files; the tests read its results. Independent references: a dense frequency sweep of the
closed loop (for gamma and the rate norm), the paper's requirement figures (eq. 18, eq. 27,
Sec. 6.2 bandwidth bound) and the all-or-nothing contract.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import ROOT
from mgrs_design.cli import main
from mgrs_design.synthesis.design import design_loops, scaled_realization
from mgrs_design.linsys import freqresp_arrays

INPUTS = ("mission.toml", "thrusters.toml", "drag_free.toml", "pitch.toml", "roll_yaw.toml")


def make_root(base: Path) -> Path:
    """A scratch repository root holding copies of the input files."""
    (base / "weights").mkdir(parents=True)
    for name in INPUTS:
        shutil.copy(ROOT / "weights" / name, base / "weights" / name)
    return base


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    root = make_root(tmp_path_factory.mktemp("design_root"))
    out = design_loops(["drag_free", "pitch", "roll_yaw"], root)
    return root, {doc["loop"]: (result, doc, paths) for result, doc, paths in out}


def _freqresp(sys, f):
    """Frequency response on a power-of-two diagonally balanced realization (an exact
    similarity; unbalanced SI matrices lose digits at the micro-hertz end of the grid), by
    a dense LU solve per frequency (numpy). Not SLICOT TB05AD (``frequency_response``): it
    reduces to Hessenberg form first, whose normwise backward error on this graded matrix
    over-estimated the reduced roll/yaw loop's sigma_max at 6.8e-8 Hz by 3e-6 relative (0.7301900
    against 0.7301878, the DC value C A^-1 B + D and AB13DD's norm, on the set of 16 Dec 2026),
    more than the 1e-6 this test allows."""
    sys = scaled_realization(sys)
    A, B, C, D = (np.asarray(getattr(sys, k), dtype=float) for k in "ABCD")
    return freqresp_arrays(A, B, C, D, 2j * np.pi * np.asarray(f), transform="none")


def _sweep_peak(sys, f):
    return np.linalg.svd(_freqresp(sys, f), compute_uv=False)[:, 0]


def _grid(result):
    """Dense log grid over every pole frequency of the closed loop, +- 2 decades."""
    lam = np.abs(np.linalg.eigvals(np.asarray(result.CL.A)))
    lo, hi = np.log10(lam.min() / (2 * np.pi)) - 2, np.log10(lam.max() / (2 * np.pi)) + 2
    return np.union1d(np.logspace(lo, hi, 6000), lam / (2 * np.pi))


@pytest.mark.parametrize("loop", ["drag_free", "pitch", "roll_yaw"])
def test_designs_are_stable_and_below_one(made, loop):
    result, doc, _ = made[1][loop]
    assert np.all(np.linalg.eigvals(np.asarray(result.CL.A)).real < 0)
    assert doc["metrics"]["stable"] is True
    assert doc["gamma"] < 1.0


@pytest.mark.parametrize("loop", ["drag_free", "pitch", "roll_yaw"])
def test_gamma_agrees_with_a_dense_frequency_sweep(made, loop):
    # an independent reference: the sweep is a lower bound that must come within 0.1 %
    result, doc, _ = made[1][loop]
    peak = _sweep_peak(result.CL, _grid(result)).max()
    assert peak <= doc["gamma"] * (1 + 1e-6)
    assert peak >= doc["gamma"] * (1 - 1e-3)


def test_paper_sec62_drag_free_acceptance(made):
    _, doc, _ = made[1]["drag_free"]
    m = doc["metrics"]
    # S bandwidth between the W_p G W_d lower bound (paper 0.0571 Hz) and 1 Hz (paper 0.154 Hz)
    assert m["lower_bound_hz"] is not None and m["s_bandwidth_hz"] is not None
    assert m["lower_bound_hz"] <= m["s_bandwidth_hz"] <= 1.0
    # eq. (18): 1/|w_p| <= 1e-7 m/rtHz over the band, so gamma < 1 implies the requirement
    assert m["max_inverse_wp_in_band"] <= 1e-7 * (1 + 1e-12)


def test_paper_eq18_inverse_wp_by_an_independent_grid(made):
    result, _, _ = made[1]["drag_free"]
    w_p = result.inputs.weights.w_p
    f = np.logspace(-2, 0, 5001)
    assert np.max(1.0 / w_p.magnitude(f)) <= result.inputs.mission.requirements \
        .control_error_m_rthz * (1 + 1e-12)


@pytest.mark.parametrize("loop", ["pitch", "roll_yaw"])
def test_paper_eq27_rate_norm_below_100_urad_s(made, loop):
    result, doc, _ = made[1][loop]
    rate = doc["metrics"]["rate_norm"]
    assert rate < result.inputs.mission.requirements.rate_rad_s_rthz   # eq. (27): 100 urad/s
    # independent: s x the true angles, recovered from z_e = W_pa angle, on a dense sweep
    f = _grid(result)
    H = _freqresp(result.CL, f)
    m = len(result.inputs.weights.axes)
    angles = H[:, :m, :] / result.inputs.weights.w_p.response(f)[:, None, None]
    sweep = np.linalg.svd(angles * (2j * np.pi * f)[:, None, None], compute_uv=False)[:, 0]
    assert sweep.max() <= rate * (1 + 1e-6)
    assert sweep.max() >= rate * (1 - 1e-3)


def _bracketing_interval(f, sig, level, direction, which):
    """Grid interval [f_i, f_i+1] of the lowest / highest crossing of ``level`` by ``sig``
    from below (``up``) or from above (``down``), from a dense sweep; None if none."""
    above = sig >= level
    idx = np.flatnonzero(~above[:-1] & above[1:] if direction == "up" else
                         above[:-1] & ~above[1:])
    if idx.size == 0:
        return None
    i = idx[0] if which == "lowest" else idx[-1]
    return f[i], f[i + 1]


@pytest.mark.parametrize("loop", ["drag_free", "pitch", "roll_yaw"])
def test_paper_sec62_sec63_bandwidths_agree_with_a_dense_sweep(made, loop):
    """The tabulated S bandwidth (sigma_max(S_o) = 1 from below, Sec. 6.2), T bandwidth
    (sigma_max(T_o) = 1/sqrt 2 from above, Sec. 6.3) and the lower bound (sigma_max(W_p G W_d)
    = 1 from above, Sec. 6.2) lie in the grid interval where a dense sweep of the responses,
    S_o = (I - G_eff K)^-1 solved pointwise, crosses the level."""
    from mgrs_design.synthesis.generalized_plant import (diagonal_weight, effective_plant,
                                                         loop_blocks, signal_names)

    result, doc, _ = made[1][loop]
    m, inp = doc["metrics"], result.inputs
    w, names = inp.weights, signal_names(loop)
    f = np.logspace(-7, 2, 18001)
    Ge = _freqresp(effective_plant(loop, inp.mission, w), f)
    K = _freqresp(result.K, f)
    eye = np.eye(Ge.shape[1])
    S = np.linalg.inv(eye[None] - Ge @ K)
    Wp = _freqresp(diagonal_weight(w.w_p, "W_p", names["measurement"]), f)
    Wd = _freqresp(diagonal_weight(list(w.w_d), "W_d", w.axes), f)
    G = _freqresp(loop_blocks(loop, inp.mission, w)["plant"], f)
    cases = (("s_bandwidth_hz", S, 1.0, "up", "lowest"),
             ("t_bandwidth_hz", eye[None] - S, 1.0 / np.sqrt(2.0), "down", "highest"),
             ("lower_bound_hz", Wp @ G @ Wd, 1.0, "down", "highest"))
    for key, H, level, direction, which in cases:
        sig = np.linalg.svd(H, compute_uv=False)[:, 0]
        interval = _bracketing_interval(f, sig, level, direction, which)
        assert interval is not None and isinstance(m[key], float), key
        lo, hi = interval
        assert lo * (1 - 1e-9) <= m[key] <= hi * (1 + 1e-9), (key, m[key], interval)


def test_artifact_contract_fields(made):
    for loop, (_, doc, paths) in made[1].items():
        assert paths[0].name == f"{loop}.json" and paths[1].name == f"{loop}.h"
        assert doc["controller"]["discrete"]["method"] == "tustin"
        assert doc["generalized_plant_discrete"]["method"] == "zoh-plant+tustin-weights"
        assert doc["metrics"]["discrete_stable"] is True
        assert set(doc["provenance"]["input_files"]) == {
            "weights/mission.toml", "weights/thrusters.toml", f"weights/{loop}.toml"}
    ins = made[1]["drag_free"][1]["controller"]["inputs"]
    assert ins == ["r_cx [m]", "r_cy [m]", "r_cz [m]"]
    assert made[1]["roll_yaw"][1]["controller"]["outputs"] == ["M_y [N m]", "M_z [N m]"]


def test_same_inputs_give_byte_identical_files_in_a_fresh_process(made, tmp_path):
    """`mgrs-design design all` in another interpreter (another hash seed, two BLAS threads
    requested by the environment) writes the same bytes as this process did."""
    root0, runs = made
    root1 = make_root(tmp_path / "again")
    env = {**os.environ, "PYTHONHASHSEED": "999", "OPENBLAS_NUM_THREADS": "2"}
    subprocess.run([sys.executable, "-c", "import sys; from mgrs_design.cli import main; "
                    f"sys.exit(main(['design', 'all', '--root', {str(root1)!r}]))"],
                   check=True, capture_output=True, cwd=ROOT, env=env)
    for loop in runs:
        for ext in (".json", ".h"):
            a = (root0 / "designs" / f"{loop}{ext}").read_bytes()
            b = (root1 / "designs" / f"{loop}{ext}").read_bytes()
            assert a == b, f"{loop}{ext} differs between two runs"


BAD_EDITS = [
    # (file, text appended or replaced, expected "file: [table] key")
    ("pitch.toml", ("poles_hz = [1.0, 1.0]", "poles_hz = []"), "[w_u] zeros_hz"),      # improper
    ("drag_free.toml", ("gain = 1.1915", "gain = -1.1915"), "[w_n] gain"),              # negative
    # a disturbance weight that no longer bounds the 4.9 uNm magnetic line at n (Sec. 5.4)
    ("pitch.toml", ("peak = 42.0", "peak = 30.0"), "[w_d.x.covers[0]] harmonic"),
    ("roll_yaw.toml", ("zeros_hz = [1.5915e-4]", "zeros_hz = [0.0]"), "[w_p] zeros_hz"),  # corner
    ("roll_yaw.toml", ("[w_n]\n", "[w_n]\ncolour = \"pink\"\n"), "[w_n] colour"),      # unknown
]


@pytest.mark.parametrize("name, edit, where", BAD_EDITS)
def test_malformed_weight_stops_design_all_and_writes_nothing(tmp_path, capsys, name, edit,
                                                              where):
    root = make_root(tmp_path)
    designs = root / "designs"
    designs.mkdir()
    sentinels = {}
    for loop in ("drag_free", "pitch", "roll_yaw"):
        for ext in (".json", ".h"):
            p = designs / f"{loop}{ext}"
            p.write_text(f"previous {loop}{ext}\n")
            sentinels[p] = p.read_bytes()
    path = root / "weights" / name
    text = path.read_text()
    assert edit[0] in text
    path.write_text(text.replace(edit[0], edit[1], 1))
    code = main(["design", "all", "--root", str(root)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.count("\n") == 0 and "Traceback" not in err
    assert f"{path}: {where}: expected" in err
    for p, content in sentinels.items():
        assert p.read_bytes() == content
    assert sorted(x.name for x in designs.iterdir()) == sorted(x.name for x in sentinels)


def test_design_command_prints_gamma_and_metrics(tmp_path, capsys):
    root = make_root(tmp_path)
    assert main(["design", "pitch", "--root", str(root), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "pitch: gamma = 0." in out and "rad/s/rtHz" in out and "S bandwidth" in out
    assert " mHz" in out and " dB" in out and " deg" in out        # numbers carry units
    assert not (root / "designs").exists()


def test_design_json_is_one_machine_readable_object(tmp_path, capsys):
    import json

    root = make_root(tmp_path)
    assert main(["design", "pitch", "--root", str(root), "--dry-run", "--json"]) == 0
    cap = capsys.readouterr()
    data = json.loads(cap.out)
    assert set(data) == {"pitch", "verdict"} and 0 < data["pitch"]["gamma"] < 1
    assert data["verdict"]["status"] == "PASS"
    assert data["pitch"]["metrics"]["s_bandwidth_hz"] > 0
    assert "design: [1/1] synthesize pitch" in cap.err       # progress stays on stderr


@pytest.mark.parametrize("loop", ["pitch", "roll_yaw"])
def test_rate_norm_agrees_with_the_pointwise_analysis(made, loop):
    # analysis.rate_transfer evaluates diag(s)[S_o G W_d, -T_o W_n] frequency by frequency from
    # the open-loop factors; ours closes the loop around the plant's rate states
    from mgrs_design.analysis.loops import rate_transfer
    from mgrs_design.synthesis.generalized_plant import (diagonal_weight, effective_plant,
                                                         loop_blocks, signal_names)

    result, doc, _ = made[1][loop]
    inp = result.inputs
    w, names = inp.weights, signal_names(loop)
    rt = rate_transfer(effective_plant(loop, inp.mission, w), result.K,
                       loop_blocks(loop, inp.mission, w)["plant"],
                       diagonal_weight(list(w.w_d), "W_d", w.axes),
                       diagonal_weight(w.w_n, "W_n", names["measurement"]))
    assert abs(rt.norm / doc["metrics"]["rate_norm"] - 1.0) < 1e-6
