"""``mgrs-design check``: the ||N||inf < 1 gate, staleness, corruption and tampering."""

from __future__ import annotations

import json
import shutil

import pytest

from mgrs_design.cli import main
from mgrs_design.synthesis.design import design_loops

from test_design import make_root


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    root = make_root(tmp_path_factory.mktemp("check_root"))
    design_loops(["drag_free", "pitch", "roll_yaw"], root)
    return root


@pytest.fixture
def root(designed, tmp_path):
    """A fresh copy of the designed scratch repository for each test."""
    dst = tmp_path / "repo"
    shutil.copytree(designed, dst)
    return dst


def test_check_passes_on_fresh_designs(root, capsys):
    assert main(["check", "--no-certificate", "--root", str(root)]) == 0
    out = capsys.readouterr().out
    for loop in ("drag_free", "pitch", "roll_yaw"):
        assert f"ok {root / 'designs' / loop}.json: gamma = 0." in out


def test_changed_weight_makes_the_design_stale(root, capsys):
    w = root / "weights" / "drag_free.toml"
    text = w.read_text()
    assert "gain = 1.1915" in text
    w.write_text(text.replace("gain = 1.1915", "gain = 1.2"))
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    err = capsys.readouterr().err
    assert f"{root / 'designs' / 'drag_free.json'}: stale: weights/drag_free.toml changed" in err
    assert "run mgrs-design design all" in err
    assert "pitch.json" not in err and "roll_yaw.json" not in err


def test_changed_mission_value_makes_every_design_stale(root, capsys):
    m = root / "weights" / "mission.toml"
    text = m.read_text()
    assert "thruster_scale = [0.95, 1.05]" in text
    m.write_text(text.replace("thruster_scale = [0.95, 1.05]", "thruster_scale = [0.94, 1.05]",
                              1))
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    err = capsys.readouterr().err
    assert err.count("stale: weights/mission.toml changed") == 3


def _reformat(path):
    """The same values written another way: a comment added, CRLF line endings."""
    text = path.read_text()
    path.write_bytes(("# reviewed, no value changed\n" + text + "# end\n")
                     .replace("\n", "\r\n").encode("utf-8"))


def test_comments_and_line_endings_leave_every_design_current(root, capsys):
    for name in ("mission.toml", "thrusters.toml", "drag_free.toml", "pitch.toml",
                 "roll_yaw.toml"):
        _reformat(root / "weights" / name)
    assert main(["check", "--no-certificate", "--root", str(root)]) == 0
    assert "inputs current" in capsys.readouterr().out
    rc = main(["mc", "--loop", "pitch", "--samples", "6", "--no-certificate", "--no-figures",
               "--root", str(root)])
    err = capsys.readouterr().err
    assert rc in (0, 1) and "stale" not in err, err          # it ran: a verdict, not a refusal


def test_changed_value_after_a_comment_edit_still_makes_mc_refuse(root, capsys):
    w = root / "weights" / "pitch.toml"
    _reformat(w)
    w.write_text(w.read_text().replace("gain = 1.0e3", "gain = 1.1e3", 1))
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    assert "pitch.json: stale: weights/pitch.toml changed" in capsys.readouterr().err
    rc = main(["mc", "--loop", "pitch", "--samples", "6", "--no-certificate", "--no-figures",
               "--root", str(root)])
    assert rc == 2 and "stale" in capsys.readouterr().err


def test_corrupt_design_file_exits_2(root, capsys):
    (root / "designs" / "pitch.json").write_text("{ not json")
    assert main(["check", "--no-certificate", "--root", str(root)]) == 2
    err = capsys.readouterr().err
    assert "pitch.json: invalid JSON" in err


def test_tampered_gamma_is_caught_by_the_recomputation(root, capsys):
    p = root / "designs" / "roll_yaw.json"
    doc = json.loads(p.read_text())
    doc["gamma"] = doc["gamma"] * 0.5
    p.write_text(json.dumps(doc))
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    err = capsys.readouterr().err
    assert "roll_yaw.json: gamma in the file" in err and "disagrees" in err


def test_tampered_controller_fails_the_norm_or_header(root, capsys):
    # scale the continuous controller: the loop changes, so the recomputed norm no longer
    # agrees with the stored gamma (and, here, the loop is no longer certified)
    p = root / "designs" / "pitch.json"
    doc = json.loads(p.read_text())
    doc["controller"]["continuous"]["C"] = [[30.0 * v for v in row]
                                           for row in doc["controller"]["continuous"]["C"]]
    p.write_text(json.dumps(doc))
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    assert "pitch.json" in capsys.readouterr().err


def test_missing_header_fails(root, capsys):
    (root / "designs" / "drag_free.h").unlink()
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    assert "drag_free.h: header missing" in capsys.readouterr().err


def test_no_designs_fails(tmp_path, capsys):
    root = make_root(tmp_path)
    assert main(["check", "--no-certificate", "--root", str(root)]) == 1
    assert "no designs" in capsys.readouterr().err
