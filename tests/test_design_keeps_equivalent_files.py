"""``mgrs-design design`` leaves committed files as they are when nothing they depend on
changed, and says for each loop whether it kept or wrote its files, and why."""

from __future__ import annotations

import os

from mgrs_design.cli import main

from helpers import copy_project


def _designs(root):
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in (root / "designs").iterdir()}


def test_unchanged_inputs_keep_every_file_untouched(tmp_path, capsys):
    root = copy_project(tmp_path / "p")
    before = _designs(root)
    assert main(["design", "pitch", "--root", str(root)]) == 0
    out = capsys.readouterr().out
    assert f"  kept {root / 'designs' / 'pitch.json'} and {root / 'designs' / 'pitch.h'}: " \
           "equivalent (largest relative system distance" in out
    assert _designs(root) == before         # same bytes, not even rewritten (same mtimes)


def test_a_changed_weight_rewrites_that_loop_and_names_the_file(tmp_path, capsys):
    root = copy_project(tmp_path / "p")
    w = root / "weights" / "pitch.toml"
    text = w.read_text()
    assert "gain = 1.0e3" in text
    w.write_text(text.replace("gain = 1.0e3", "gain = 1.01e3", 1))
    before = _designs(root)
    assert main(["design", "pitch", "--root", str(root)]) == 0
    out = capsys.readouterr().out
    assert f"  wrote {root / 'designs' / 'pitch.json'}" in out
    assert "inputs changed: weights/pitch.toml" in out
    after = _designs(root)
    assert after["pitch.json"][0] != before["pitch.json"][0]
    assert after["drag_free.json"][0] == before["drag_free.json"][0]      # carried over
    assert main(["check", "--no-certificate", "--root", str(root)]) == 0


def test_a_committed_design_that_differs_is_rewritten_saying_what_differs(tmp_path, capsys):
    import json

    root = copy_project(tmp_path / "p")
    p = root / "designs" / "roll_yaw.json"
    doc = json.loads(p.read_text())
    doc["metrics"]["peak_s"] *= 1.01
    p.write_text(json.dumps(doc, indent=2))
    assert main(["design", "roll-yaw", "--root", str(root)]) == 0
    out = capsys.readouterr().out
    assert "  wrote " in out and "the design differs: metrics.peak_s: stored" in out
    assert main(["check", "--no-certificate", "--root", str(root)]) == 0
    assert os.path.exists(root / "designs" / "roll_yaw.h")
