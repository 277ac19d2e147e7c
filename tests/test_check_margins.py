"""The margins gate and the second norm method of ``check`` (mgrs_design.certification.gate).

Each case mutates what the gate guards and asserts that the *named* gate refuses it:

* weights that violate a margin (``[w_s]``, the mixed-sensitivity term, removed from the
  drag-free weights; written with ``design --force``): ``check`` exits 1 naming the loop, the
  channel, the margin, its value and the requirement;
* a tightened requirement in the mission's ``[margins]`` (gain margin 20 dB);
* a tampered ``metrics.margins`` (the margins are recomputed from the file's matrices);
* an engine whose ``||N||inf`` is off in the 5th digit against SLICOT AB13DD / a frequency
  sweep (the second, independent norm method).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from mgrs_design.certification import gate as certify
from mgrs_design.cli import main

from helpers import copy_project
from mgrs_design.inputs.mission import load_mission

REPO = Path(__file__).resolve().parents[1]
LOOPS = ("drag_free", "pitch", "roll_yaw")


@pytest.fixture
def root(tmp_path):
    """weights/ and the committed designs/ set copied to a scratch project folder."""
    return copy_project(tmp_path)


def _remove_table(text: str, name: str) -> str:
    i = text.index(f"[{name}]")
    j = text.find("\n[", i + 1)
    return text[:i] + ("" if j < 0 else text[j + 1:])


def _tamper(path: Path, edit) -> None:
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc, indent=1))


def test_weights_without_sensitivity_term_fail_the_margin_gate_by_name(root, capsys):
    # Source: the gate's own contract. Without W_s the drag-free loop-at-a-time gain margin
    # falls to about 5.2 dB (the value reported before the sensitivity weight existed),
    # below the 6 dB requirement of weights/mission.toml [margins].
    w = root / "weights" / "drag_free.toml"
    w.write_text(_remove_table(w.read_text(), "w_s"))
    assert main(["design", "drag-free", "--force", "--root", str(root)]) == 1
    capsys.readouterr()
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    err = capsys.readouterr().err.splitlines()
    pat = re.compile(r"FAIL: .*drag_free\.json: margin: drag_free \((continuous|discrete)\): "
                     r"(input u_T[xyz]|output r_c[xyz]): gain margin = (\d+\.\d+) dB below "
                     r"the required 6 dB$")
    hits = [m for m in map(pat.search, err) if m]
    assert {m.group(1) for m in hits} == {"continuous", "discrete"}
    assert all(float(m.group(3)) < 6.0 for m in hits)
    assert not any("pitch.json" in ln or "roll_yaw.json" in ln for ln in err)

    # the stored margins edited to pass: the recomputation still fails the loop, and says
    # that the file's margins disagree with its matrices
    def edit(doc):
        for kind in ("continuous", "discrete"):
            for item in doc["metrics"]["margins"][kind]["loop_at_a_time"]:
                item["gain_margin_db"] = 12.0
    path = root / "designs" / "drag_free.json"
    _tamper(path, edit)
    mission = load_mission(root / "weights" / "mission.toml")
    fails, _ = certify.check_design(path, root, mission)
    assert any(pat.search("FAIL: " + ln) for ln in fails)
    assert any("metrics.margins disagree with the margins recomputed" in ln
               and "gain_margin_db: stored 12.0" in ln for ln in fails)


def test_tightened_gain_margin_requirement_fails_naming_it(root):
    mission = load_mission(root / "weights" / "mission.toml")
    path = root / "designs" / "pitch.json"
    fails, _ = certify.check_design(path, root, mission)
    assert fails == []
    tight = dataclasses.replace(mission, margins=dataclasses.replace(mission.margins,
                                                                     gain_margin_db=20.0))
    fails, _ = certify.check_design(path, root, tight)
    assert fails
    pat = re.compile(r"pitch\.json: margin: pitch \((continuous|discrete)\): (input|output) "
                     r"\S+: gain margin = (\d+\.?\d*) dB below the required 20 dB$")
    assert all(pat.search(ln) for ln in fails), fails
    assert all(float(pat.search(ln).group(3)) < 20.0 for ln in fails)


def test_tightened_requirement_in_mission_file_fails_check(root, capsys):
    m = root / "weights" / "mission.toml"
    text = m.read_text()
    assert "\ngain_margin_db = 6.0" in text
    m.write_text(text.replace("\ngain_margin_db = 6.0", "\ngain_margin_db = 20.0"))
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    err = capsys.readouterr().err
    for loop in LOOPS:
        assert re.search(rf"{loop}\.json: margin: {loop} \(continuous\): .* gain margin = "
                         r"\S+ dB below the required 20 dB", err)


def test_tampered_stored_margin_is_caught(root):
    mission = load_mission(root / "weights" / "mission.toml")
    path = root / "designs" / "pitch.json"
    before = json.loads(path.read_text())["metrics"]["margins"]["discrete"]["disk_input"]

    def edit(doc):
        doc["metrics"]["margins"]["discrete"]["disk_input"]["alpha"] *= 1.001
    _tamper(path, edit)
    fails, _ = certify.check_design(path, root, mission)
    assert len(fails) == 1
    assert ("metrics.margins disagree with the margins recomputed from the file's matrices"
            in fails[0])
    assert "metrics.margins.discrete.disk_input.alpha: stored" in fails[0]
    # the recomputed value is the original: exactly on the machine that wrote the set, to the
    # margin computation's 1e-9 refinement on another BLAS (measured 7.6e-14)
    got = float(re.search(r"disk_input\.alpha: stored \S+, recomputed (\S+?)[,;)]?(?:\s|$)",
                          fails[0]).group(1))
    assert got == pytest.approx(before["alpha"], rel=1e-9)


def test_second_norm_method_on_analytic_systems():
    # Source: analytic. 1 / (s + 2): ||G||inf = 1/2 at DC. The second-order
    # w_n^2 / (s^2 + 2 zeta w_n s + w_n^2) peaks at 1 / (2 zeta sqrt(1 - zeta^2)).
    v, _ = certify.second_norm([[-2.0]], [[1.0]], [[1.0]], [[0.0]])
    assert v == pytest.approx(0.5, rel=1e-9)
    zeta, wn = 0.05, 3.0
    A = [[0.0, 1.0], [-wn ** 2, -2 * zeta * wn]]
    v, _ = certify.second_norm(A, [[0.0], [wn ** 2]], [[1.0, 0.0]], [[0.0]])
    assert v == pytest.approx(1 / (2 * zeta * math.sqrt(1 - zeta ** 2)), rel=1e-8)
    # discrete: z -> 0.5 / (z - 0.5) peaks at z = 1 with 1
    v, _ = certify.second_norm([[0.5]], [[1.0]], [[0.5]], [[0.0]], 0.1)
    assert v == pytest.approx(1.0, rel=1e-9)


def test_engine_norm_off_in_fifth_digit_fails_the_second_norm_method(root, monkeypatch):
    import mgrs_design.hinf as hinf

    mission = load_mission(root / "weights" / "mission.toml")
    path = root / "designs" / "pitch.json"
    real = hinf.hinfnorm

    def off(sys, *a, **kw):
        n, w = real(sys, *a, **kw)
        return n * (1 + 1e-5), w
    monkeypatch.setattr(hinf, "hinfnorm", off)
    fails, _ = certify.check_design(path, root, mission, gamma_rtol=1e-3)
    hit = [ln for ln in fails if "second norm method: ||F_l(P, K)||inf" in ln]
    assert len(hit) == 1 and "> 1e-06 (relative)" in hit[0], fails
    # the discrete norm, too
    monkeypatch.setattr(hinf, "hinfnorm", real)
    real_d = certify.discrete_hinfnorm

    def off_d(*a, **kw):
        n, w, s = real_d(*a, **kw)
        return n * (1 + 1e-5), w, s
    monkeypatch.setattr(certify, "discrete_hinfnorm", off_d)
    fails, _ = certify.check_design(path, root, mission, gamma_rtol=1e-3)
    assert [ln for ln in fails if "second norm method" in ln] == [
        ln for ln in fails if "second norm method: discrete ||N_d||inf" in ln]
    assert len([ln for ln in fails if "second norm method" in ln]) == 1, fails



def test_figures_command_finds_the_project_and_writes_margins_figures(root, monkeypatch,
                                                                        capsys):
    from mgrs_design.plots.design import FIGURES
    from mgrs_design.plots.margins import MARGIN_FIGURES

    sub = root / "designs"
    monkeypatch.chdir(sub)                  # the project is found from a subfolder
    assert main(["figures"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "figures: margins figure of drag_free" in out
    for name in FIGURES + MARGIN_FIGURES:
        p = root / "build" / "figures" / name
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    assert not (sub / "docs").exists()


@pytest.mark.parametrize("which", ["input", "output", "both"])
def test_pruned_disk_margin_search_finds_the_full_curves_minimum(which):
    # Source: the full curve on the same grid (no pruning) is the reference; pruning skips
    # only points whose upper bound of mu is below the largest mu found.
    from mgrs_design.margins import disk_alpha_curve, loop_response, margin_grid_hz
    from mgrs_design.margins.report import p22_arrays

    doc = json.loads((REPO / "designs" / "roll_yaw.json").read_text())
    K = tuple(np.asarray(doc["controller"]["continuous"][k]) for k in "ABCD")
    G = p22_arrays(doc["generalized_plant"])
    f = margin_grid_hz(G, K, points_per_decade=40)
    resp = loop_response(G, K)
    full = disk_alpha_curve(resp, f, which)
    part = disk_alpha_curve(resp, f, which, prune=True, batch=4)
    assert int(np.argmin(part)) == int(np.argmin(full))
    assert part.min() == full.min()
    assert np.all(part >= full.min())
    assert np.sum(part != full) > 0        # something was pruned
