"""The gate cannot be fooled: tampered, missing, stale and refused design sets.

Source: the adversarial-user report on the release ("silent wrong answers and mixed sets"):
each case mutates one thing the gate guards and asserts that the *named* check refuses it.
Every case runs in-process through :func:`mgrs_design.cli.main` on a scratch copy of the
repository's committed input files and design set (``designs/`` with its ``SHA256SUMS``).
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
from pathlib import Path

import pytest

from mgrs_design.commands._progress import without_progress
from mgrs_design.artifact import read_design, write_header
from mgrs_design.artifact.outputset import MANIFEST_NAME, manifest_text
from mgrs_design.cli import main

from helpers import copy_project

REPO = Path(__file__).resolve().parents[1]
LOOPS = ("drag_free", "pitch", "roll_yaw")


@pytest.fixture
def root(tmp_path):
    """weights/ and the committed designs/ set (JSON, headers, manifest) copied."""
    return copy_project(tmp_path)


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir()) if p.is_file()}


def _run(capsys, *argv):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err
    return rc, cap.out, without_progress(cap.err)


def _edit(root: Path, loop: str, edit, *, header: bool = False, seal: bool = True) -> None:
    """Edit ``designs/<loop>.json``; optionally regenerate its header and rewrite the manifest
    (a tamperer who covers his tracks, to reach the checks behind the content digest)."""
    p = root / "designs" / f"{loop}.json"
    doc = json.loads(p.read_text())
    edit(doc)
    p.write_text(json.dumps(doc, indent=2))
    if header:
        write_header(p.with_suffix(".h"), read_design(p))
    if seal:
        d = root / "designs"
        files = {f"{lp}{e}": (d / f"{lp}{e}").read_bytes() for lp in LOOPS for e in (".json", ".h")}
        (d / MANIFEST_NAME).write_text(manifest_text(files))


def test_check_passes_on_the_committed_set(root, capsys):
    rc, out, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 0 and err == []
    assert out.count("ok ") == 3


# -- a loop missing -------------------------------------------------------------------------------
def test_check_fails_when_a_declared_loop_is_missing(root, capsys):
    (root / "designs" / "pitch.json").unlink()
    (root / "designs" / "pitch.h").unlink()
    rc, out, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 1
    assert f"mgrs-design check: FAIL: {root / 'designs' / 'pitch.json'}: missing: every " \
           "declared loop (drag_free, pitch, roll_yaw) needs its design; run mgrs-design design all" in err
    assert "ok " in out and "drag_free.json" in out and "roll_yaw.json" in out


# -- tampered artifacts ---------------------------------------------------------------------------
def test_tamper_continuous_controller_fails_the_discretization_check(root, capsys):
    def edit(doc):
        doc["controller"]["continuous"]["C"][0][0] *= 1.001
    _edit(root, "pitch", edit)
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 1
    assert any("pitch.json: controller.discrete." in e and "(Tustin + 1-sample delay of "
               "controller.continuous)" in e for e in err), err


def test_tamper_discrete_controller_with_header_regenerated_fails(root, capsys):
    def edit(doc):
        doc["controller"]["discrete"]["B"][0][0] *= 1.001
    _edit(root, "pitch", edit, header=True)
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 1
    assert any("pitch.json: controller.discrete.B[0, 0]" in e and "Tustin" in e for e in err), err


def test_discrete_controller_with_a_state_sign_flipped_still_passes(root, capsys):
    """A balanced realization is unique only up to the sign of each state (another BLAS may
    flip one: measured on drag-free between two machines). Flipping state 3 of the exported
    drag-free controller (the exact similarity S = diag(1, 1, 1, -1, 1, ...)) leaves the same
    controller, which the gate must accept; the tamper tests above show that it still refuses
    a changed coefficient."""
    import numpy as np

    def edit(doc):
        kd = doc["controller"]["discrete"]
        A, B, C = (np.array(kd[k], dtype=float) for k in "ABC")
        s = np.ones(A.shape[0])
        s[3] = -1.0
        kd["A"] = (s[:, None] * A * s[None, :]).tolist()
        kd["B"] = (s[:, None] * B).tolist()
        kd["C"] = (C * s[None, :]).tolist()
    _edit(root, "drag_free", edit, header=True)
    rc, out, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 0 and err == [], err
    assert out.count("ok ") == 3


def test_tamper_discrete_controller_is_refused_by_simulate_c(root, capsys, monkeypatch):
    def edit(doc):
        doc["controller"]["discrete"]["B"][0][0] *= 1.001
    _edit(root, "pitch", edit, header=True, seal=False)
    monkeypatch.chdir(root)
    rc, out, err = _run(capsys, "simulate", "--controller", "c", "--hours", "0.1",
                        "--no-figures", "--out", root / "sim")
    assert rc == 2 and len(err) == 1 and out == ""
    assert "pitch.json: expected sha256" in err[0] and "changed after the set" in err[0]


def _bump_7th_digit(g: float) -> float:
    return g + 10.0 ** (math.floor(math.log10(abs(g))) - 6)


def test_tamper_gamma_in_its_7th_digit_fails(root, capsys):
    def edit(doc):
        doc["gamma"] = _bump_7th_digit(doc["gamma"])
    _edit(root, "roll_yaw", edit)
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 1
    assert any("roll_yaw.json: gamma in the file" in e and "disagrees with the recomputed" in e
               for e in err), err


def test_tamper_without_resealing_fails_the_content_digest(root, capsys):
    def edit(doc):
        doc["metrics"]["peak_s"] = 1.0
    _edit(root, "drag_free", edit, seal=False)
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 1
    assert any("drag_free.json: content digest: expected sha256" in e for e in err), err


def test_check_rebuild_catches_a_consistent_tamper(root, capsys):
    # gamma_full_order is a figure of the full-order controller, which the file does not hold:
    # check holds it to the reduction rule and the engine's bracket (an edit of 0.1 % keeps
    # both), and only re-synthesis can tell
    def edit(doc):
        doc["metrics"]["gamma_full_order"] = doc["metrics"]["gamma_full_order"] * 1.001
    _edit(root, "pitch", edit, header=True)
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 0
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root, "--rebuild")
    assert rc == 1
    assert any(f"{root / 'designs' / 'pitch.json'}: rebuild: metrics.gamma_full_order: stored " in e
               and "recomputed" in e for e in err), err


# -- stale designs --------------------------------------------------------------------------------
def test_sampling_rate_change_is_stale_not_corrupt(root, capsys):
    m = root / "weights" / "mission.toml"
    text = m.read_text()
    assert "attitude_hz = 5.0" in text
    m.write_text(text.replace("attitude_hz = 5.0", "attitude_hz = 4.0", 1))
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 1                                  # a stale design, not exit 2 (corrupt)
    assert not any(": error:" in e for e in err)
    assert any("pitch.json: stale: controller.discrete.dt is 0.2 s but 1 / [sampling] "
               "attitude_hz" in e and "run mgrs-design design all" in e for e in err), err


def test_weights_edited_while_designing_is_stale(root, capsys, monkeypatch):
    """The provenance hash is of the bytes parsed: an edit after the loader read the file (as
    with ``design all & sed -i ...``) must leave a design that check calls stale."""
    import mgrs_design.synthesis.design as dmod

    real = dmod.load_weights
    w = root / "weights" / "pitch.toml"

    def load_then_edit(path, *a, **kw):
        out = real(path, *a, **kw)
        if Path(path).name == "pitch.toml":
            text = w.read_text()
            assert "gain = 1.0e3" in text
            w.write_text(text.replace("gain = 1.0e3", "gain = 1.5e3", 1))
        return out

    monkeypatch.setattr(dmod, "load_weights", load_then_edit)
    rc, _, _ = _run(capsys, "design", "pitch", "--root", root)
    assert rc == 0
    monkeypatch.setattr(dmod, "load_weights", real)
    rc, out, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 1
    assert any("pitch.json: stale: weights/pitch.toml changed" in e for e in err), err


# -- design refuses a set that fails the gate -----------------------------------------------------
@pytest.mark.parametrize("file, old, new, why", [
    ("mission.toml", "delay_samples = 1 ", "delay_samples = 100 ",
     "the discrete loop (ZOH plant, exported controller) is unstable"),
    ("pitch.toml", "[w_p]\n", "[w_p]\ngain = 0.001\n", "is not below 1"),
], ids=["delay-100-samples", "w_p-gain-0.001"])
def test_design_refuses_a_set_failing_the_gate(root, capsys, file, old, new, why):
    w = root / "weights" / file
    text = w.read_text()
    assert old in text
    w.write_text(text.replace(old, new, 1))
    before = _digests(root / "designs")
    loop = "all" if file == "mission.toml" else "pitch"
    rc, _, err = _run(capsys, "design", loop, "--root", root)
    assert rc == 1
    assert any(e.startswith("mgrs-design design: FAIL: ") and why in e for e in err), err
    assert err[-1].startswith("mgrs-design design: failed check's gate; nothing was written")
    assert _digests(root / "designs") == before
    rc, _, err = _run(capsys, "design", loop, "--root", root, "--force")
    assert rc == 1 and _digests(root / "designs") != before
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 1 and any(why in e for e in err)


# -- mc refuses what simulate refuses -------------------------------------------------------------
def _mc(capsys, root):
    return _run(capsys, "mc", "--root", root, "--samples", "2", "--no-figures",
                "--out", root / "mcout")


def test_mc_refuses_a_stale_design(root, capsys):
    w = root / "weights" / "drag_free.toml"
    text = w.read_text()
    assert "gain = 1.1915" in text
    w.write_text(text.replace("gain = 1.1915", "gain = 1.2", 1))       # a value, not a comment
    rc, out, err = _mc(capsys, root)
    assert rc == 2 and len(err) == 1 and out == ""
    assert "drag_free.json: provenance.input_files" in err[0] and "stale design" in err[0]
    assert not (root / "mcout").exists()


def test_mc_refuses_a_tampered_gamma(root, capsys):
    def edit(doc):
        doc["gamma"] = 0.5
    _edit(root, "drag_free", edit, seal=False)
    rc, out, err = _mc(capsys, root)
    assert rc == 2 and len(err) == 1 and out == ""
    assert "drag_free.json: expected sha256" in err[0]


# -- messages -------------------------------------------------------------------------------------
def _nested(depth: int):
    v: object = 1.0
    for _ in range(depth):
        v = {"x": v}
    return v


def test_metrics_nested_5000_deep_is_one_line_and_check_goes_on(root, capsys):
    p = root / "designs" / "pitch.json"
    text = p.read_text()
    deep = '{"x": ' * 5000 + "1.0" + "}" * 5000
    p.write_text(text.replace('"metrics": {', f'"metrics": {{"deep": {deep},', 1))
    rc, out, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 2 and len(err) == 1
    assert err[0].startswith(f"mgrs-design check: error: {p}: <document>:") and "nested" in err[0]
    assert "drag_free.json" in out and "roll_yaw.json" in out   # the others were checked


def test_metrics_nested_5000_deep_in_mc_is_one_line(root, capsys):
    p = root / "designs" / "drag_free.json"
    text = p.read_text()
    deep = '{"x": ' * 5000 + "1.0" + "}" * 5000
    p.write_text(text.replace('"metrics": {', f'"metrics": {{"deep": {deep},', 1))
    d = root / "designs"
    files = {f"{lp}{e}": (d / f"{lp}{e}").read_bytes() for lp in LOOPS for e in (".json", ".h")}
    (d / MANIFEST_NAME).write_text(manifest_text(files))
    rc, out, err = _mc(capsys, root)
    assert rc == 2 and len(err) == 1 and "nested" in err[0] and "drag_free.json" in err[0]


def test_unknown_metrics_value_message_keeps_its_reason(root, capsys):
    def edit(doc):
        doc["metrics"]["unknown_table"] = {f"key_{i}": list(range(20)) for i in range(20)}
    _edit(root, "pitch", edit)
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 2 and len(err) == 1
    assert "metrics.unknown_table" in err[0] and "is not of type" in err[0], err
    assert err[0].endswith("(schema.json)")


def test_design_json_being_a_directory_names_the_file(root, capsys):
    p = root / "designs" / "pitch.json"
    p.unlink()
    p.mkdir()
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 2 and len(err) == 1
    assert err[0] == f"mgrs-design check: error: {p}: <file>: expected a file, found a directory"
    rc, _, err = _mc(capsys, root)     # mc reads only drag_free, through the same manifest
    assert rc in (0, 1)
    rc, _, err = _run(capsys, "design", "pitch", "--root", root)   # a new set replaces it
    assert rc == 0 and p.is_file()
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 0, err


# -- edits just beyond each tolerance, through the command -------------------------------------
def _largest_entry(matrix):
    import numpy as np
    M = np.abs(np.array(matrix, dtype=float))
    return tuple(int(i) for i in np.unravel_index(int(np.argmax(M)), M.shape))


def _edit_controller_entry(doc):
    C = doc["controller"]["continuous"]["C"]
    i, j = _largest_entry(C)
    C[i][j] *= 1.0 + 1e-6


def _edit_margin(doc):
    # MARGIN_RTOL_DEFAULT is 1e-6: ten times that
    doc["metrics"]["margins"]["continuous"]["loop_at_a_time"][0]["phase_margin_deg"] *= 1 + 1e-5


@pytest.mark.parametrize("loop, edit, named", [
    ("pitch", lambda doc: doc.update(gamma=_bump_7th_digit(doc["gamma"])), "gamma in the file"),
    ("drag_free", _edit_margin,
     "metrics.margins.continuous.loop_at_a_time[0].phase_margin_deg: stored"),
    ("roll_yaw", _edit_controller_entry, "roll_yaw.json: controller.discrete."),
], ids=["gamma-7th-digit", "margin-beyond-its-tolerance", "controller-entry-1e-6"])
def test_check_fails_an_edit_beyond_its_tolerance_naming_the_quantity(root, capsys, loop, edit,
                                                                      named):
    _edit(root, loop, edit, header=True)
    rc, _, err = _run(capsys, "check", "--no-certificate", "--root", root)
    assert rc == 1
    assert any(named in e for e in err), err
