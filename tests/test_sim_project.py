"""``simulate`` finds its project folder like every command: ``--root DIR``, else the nearest
parent holding ``weights/mission.toml``; outputs default to ``<root>/build/simulate``."""

from __future__ import annotations

import re

import json
import os
from pathlib import Path

from mgrs_design.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_simulate_with_root_from_elsewhere_writes_into_the_project(tmp_path, capsys,
                                                                   monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = ROOT / "build" / "simulate" / "json" / "summary.json"
    before = out.stat().st_mtime_ns if out.exists() else None
    code = main(["simulate", "--hours", "0.06", "--root", str(ROOT), "--no-figures", "--json"])
    s = json.loads(capsys.readouterr().out)
    assert code in (0, 1) and s["hours"] == 0.06
    assert out.exists() and out.stat().st_mtime_ns != before
    assert not (tmp_path / "build").exists() and os.listdir(tmp_path) == []


def test_simulate_outside_a_project_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = main(["simulate", "--hours", "0.06", "--no-figures"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "weights/mission.toml" in err[0]


def test_simulate_not_on_a_terminal_prints_one_line_per_stage(tmp_path, capsys):
    code = main(["simulate", "--hours", "0.06", "--root", str(ROOT), "--no-figures",
                 "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code in (0, 1)
    assert all(line.startswith("simulate: ") for line in err) and 3 <= len(err) <= 12
    assert re.sub(r" \(t = \d+\.\d s\)$", "", err[-1]).endswith(str(tmp_path / "o" / "json"))
