"""What a new user meets first: one spelling of every loop name, messages that name the typo,
units and a verdict on every run, no warning for a valid box.

The commands run on a scratch project designed afresh (``design_loops`` on copies of the input
files), so the designs' provenance is that of the code under test.
"""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import mgrs_design as mg
from mgrs_design.cli import main
from mgrs_design.synthesis.design import design_loops
from mgrs_design.errors import InputError
from mgrs_design.inputs.project import loop_name

from helpers import ROOT
from test_design import make_root


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    root = make_root(tmp_path_factory.mktemp("first_use"))
    shutil.copy(ROOT / "weights" / "truth.toml", root / "weights" / "truth.toml")
    design_loops(["drag_free", "pitch", "roll_yaw"], root)
    return root


@pytest.fixture
def root(designed, tmp_path):
    dst = tmp_path / "project"
    shutil.copytree(designed, dst)
    return dst


def _last_line(text: str) -> str:
    return text.strip().splitlines()[-1]


# -- one spelling of every loop name -------------------------------------------------------------
def test_loop_name_reads_a_hyphen_as_an_underscore_and_suggests_the_nearest():
    assert [loop_name(n) for n in ("drag-free", "drag_free", "pitch", "roll-yaw")] == \
        ["drag_free", "drag_free", "pitch", "roll_yaw"]
    with pytest.raises(InputError, match=r"loop: expected one of drag_free, pitch, roll_yaw "
                                         r".*did you mean roll_yaw\?"):
        loop_name("rol-yaw")


def test_design_command_accepts_both_spellings_and_prints_one(tmp_path, capsys):
    root = make_root(tmp_path)
    outs = []
    for spelling in ("drag_free", "drag-free"):
        assert main(["design", spelling, "--dry-run", "--root", str(root)]) == 0
        outs.append(capsys.readouterr().out)
    assert outs[0] == outs[1] and "drag_free" in outs[0] and "drag-free" not in outs[0]


def test_python_api_accepts_both_spellings(tmp_path):
    proj = mg.load_project(make_root(tmp_path))
    assert proj.weight("roll-yaw", "w_u") == proj.weight("roll_yaw", "w_u")
    assert proj.project.weight_file("drag-free").name == "drag_free.toml"
    d = proj.design("roll-yaw")
    assert d.loop == "roll_yaw" and 0 < d.gamma < 1


def test_a_weight_file_may_name_its_loop_with_a_hyphen(tmp_path):
    root = make_root(tmp_path)
    w = root / "weights" / "roll_yaw.toml"
    assert 'loop = "roll_yaw"' in w.read_text()
    w.write_text(w.read_text().replace('loop = "roll_yaw"', 'loop = "roll-yaw"', 1))
    assert mg.load_project(root).loop_weights("roll_yaw").loop == "roll_yaw"


def test_python_errors_name_the_argument_and_the_cli_the_flag(tmp_path, capsys):
    with pytest.raises(InputError) as exc:
        mg.load_project(tmp_path)
    assert ": root: expected a project folder" in str(exc.value) and "--root" not in str(exc.value)
    assert main(["check", "--no-certificate", "--root", str(tmp_path)]) == 2
    assert ": --root: expected a project folder" in capsys.readouterr().err


# -- messages ------------------------------------------------------------------------------------
def test_a_misspelt_key_is_named_with_the_key_it_stands_for(tmp_path, capsys):
    root = make_root(tmp_path)
    w = root / "weights" / "pitch.toml"
    text = w.read_text()
    assert "gain = 1.0e3" in text
    w.write_text(text.replace("gain = 1.0e3", "gian = 1.0e3", 1))
    assert main(["design", "pitch", "--dry-run", "--root", str(root)]) == 2
    err = capsys.readouterr().err
    assert "[w_u] gian: expected a known key (did you mean gain?), found <unknown key 'gian'>" \
        in err
    # an unknown key beside the valid one: the nearest key read is suggested
    w.write_text(text.replace("gain = 1.0e3", "gain = 1.0e3\ngainn = 2.0", 1))
    assert main(["design", "pitch", "--dry-run", "--root", str(root)]) == 2
    assert "[w_u] gainn: expected a known key (did you mean gain?)" in capsys.readouterr().err


def test_a_project_never_designed_says_no_designs_yet(tmp_path, capsys):
    assert main(["init", str(tmp_path / "new")]) == 0
    capsys.readouterr()
    for argv in (["mc", "--samples", "6"], ["simulate", "--hours", "0.1"]):
        assert main([*argv, "--root", str(tmp_path / "new")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "no designs yet: run mgrs-design design all" in err[0], err
        assert "hand-assembled" not in err[0]


def test_a_pinned_uncertainty_range_is_a_valid_box_without_a_warning():
    from mgrs_design.robust.perturbed import coordinates
    from mgrs_design.robust.uncertainty import ParameterSpace

    space = ParameterSpace("drag_free", ("misalignment_x", "time_constant"),
                           np.array([0.0, 0.02]), np.array([0.0, 0.04]), np.array([0.0, 0.026]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = coordinates(space)
        delta = c.normalized(np.array([0.0, 0.03]))
    assert c.half[0] == 0.0 and c.centre[0] == 0.0 and delta[0] == 0.0
    # the time constant in the coordinate 1 / tau: [25, 50] 1/s
    assert c.centre[1] == pytest.approx(37.5) and c.half[1] == pytest.approx(12.5)


# -- a verdict on every run ----------------------------------------------------------------------
def test_mc_ends_with_a_verdict_naming_each_failed_requirement_and_exits_by_it(root, capsys):
    out = root / "mc"
    rc = main(["mc", "--loop", "drag-free", "--samples", "12", "--no-certificate",
               "--no-figures", "--root", str(root), "--out", str(out)])
    line = _last_line(capsys.readouterr().out)
    rows = (out / "drag_free" / "samples.csv").read_text().strip().splitlines()
    col = rows[0].split(",").index("hinf")
    above = sum(not float(r.split(",")[col]) < 1.0 for r in rows[1:])
    assert line.endswith(f"; open {out / 'drag_free' / 'summary.json'}")
    if rc == 0:
        assert line.startswith("PASS mc drag_free: every requirement met in 12 of 12 samples")
    else:
        assert rc == 1 and line.startswith("FAIL mc drag_free: ")
        assert (f"||N||inf < 1 not met in {above} of 12 samples" in line) == (above > 0)
    assert (rc == 1) == (above > 0 or "margin" in line or "stability" in line)


def test_mc_json_carries_the_same_verdict_and_the_line_goes_to_stderr(root, capsys):
    rc = main(["mc", "--loop", "pitch", "--samples", "6", "--no-certificate", "--no-figures",
               "--json", "--root", str(root), "--out", str(root / "mc")])
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    v = doc["verdict"]
    assert v["status"] == ("PASS" if rc == 0 else "FAIL") and v["passed"] == (rc == 0)
    assert _last_line(cap.err).startswith(f"{v['status']} mc pitch: ")
    assert v["file"] == str(root / "mc" / "pitch" / "summary.json")


def test_check_ends_with_its_verdict_and_a_missing_design_fails_it(root, capsys):
    assert main(["check", "--no-certificate", "--root", str(root)]) == 0
    assert _last_line(capsys.readouterr().out) == (
        f"PASS check: 3 of 3 designs pass every check (mu certificates not checked); open "
        f"{root / 'designs'}")
    (root / "designs" / "roll_yaw.json").unlink()
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    line = _last_line(capsys.readouterr().out)
    assert line.startswith("FAIL check: ") and "roll_yaw: missing" in line


def test_simulate_gate_lines_carry_units_and_the_run_ends_with_its_verdict(root, capsys):
    rc = main(["simulate", "--hours", "0.06", "--no-figures", "--root", str(root),
               "--out", str(root / "sim")])
    lines = capsys.readouterr().out.strip().splitlines()
    units = {"rc_asd": "m/rtHz", "residual_acceleration": "m/s^2/rtHz",
             "attitude_angle": "rad/rtHz", "attitude_rate": "rad/s/rtHz",
             "thrust_bounds": "steps"}
    summary = json.loads((root / "sim" / "json" / "summary.json").read_text())
    for name, unit in units.items():
        gate = [ln for ln in lines if ln.startswith(f"gate {name}: ")]
        assert len(gate) == 1 and gate[0].count(f" {unit}") == 2, gate
        ratio = summary["gates"][name].get("ratio")
        if ratio is not None:           # two significant digits, never "0.00"
            assert f"({ratio:.2g} x the requirement)" in gate[0]
    assert lines[-1].startswith(("PASS simulate: ", "FAIL simulate: "))
    assert lines[-1].startswith("PASS") == (rc == 0) == summary["passed"]
    for name in summary["failed_gates"]:
        assert name in lines[-1]
