"""docs/tutorial.md runs as written and prints what it shows.

Source: the tutorial itself. Its ``python`` blocks run in order, in one namespace, in a fresh
folder made by ``mgrs-design init my-mission``; their printed output must equal the tutorial's
``text`` blocks, and the user code (without comments and blank lines) stays under 15 lines.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TUTORIAL = REPO / "docs" / "tutorial.md"


def _blocks(kind: str) -> list[str]:
    return re.findall(rf"^```{kind}\n(.*?)^```", TUTORIAL.read_text(), flags=re.S | re.M)


def _code_lines(src: str) -> list[str]:
    return [ln for ln in src.splitlines() if ln.strip() and not ln.strip().startswith("#")]


def test_tutorial_tuning_loop_is_under_fifteen_lines():
    code = _blocks("python")
    assert len(code) >= 2                          # the loop, then the write
    lines = [ln for b in code for ln in _code_lines(b)]
    assert len(lines) < 15, lines


def test_tutorial_runs_and_prints_what_it_shows(tmp_path, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    import matplotlib
    matplotlib.use("Agg")
    from mgrs_design.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["init", "my-mission"]) == 0
    out = io.StringIO()
    namespace: dict = {}
    with contextlib.redirect_stdout(out):
        for block in _blocks("python"):
            exec(compile(block, str(TUTORIAL), "exec"), namespace)
    assert out.getvalue() == "".join(_blocks("text"))
    assert (tmp_path / "pitch_tuning.png").stat().st_size > 0
    assert (tmp_path / "my-mission" / "designs" / "pitch.json").is_file()
    assert "zeros_hz = [0.02, 0.02]" in (tmp_path / "my-mission" / "weights" /
                                         "pitch.toml").read_text()
    import matplotlib.pyplot as plt
    plt.close("all")
    # the written design is current for check's stale-input gate
    from mgrs_design.artifact.io import read_design, stale_inputs
    root = tmp_path / "my-mission"
    assert stale_inputs(read_design(root / "designs" / "pitch.json"), root) == []
