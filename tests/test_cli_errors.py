"""The user's mistakes on the command line: one stderr line, exit 2, no traceback, files intact.

Source: the CLI's documented contract ("bad input gets a one-line error that names the file, the key, what
was expected and what was found, and exit status 2; no traceback for a user's mistake; a failed
or interrupted run leaves the previous files intact"). Every case runs in-process through
:func:`mgrs_design.cli.main` on copies of the repository's input files in ``tmp_path``.
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
from pathlib import Path

import pytest

from mgrs_design.cli import COMMANDS, main
from mgrs_design.commands._progress import without_progress

REPO = Path(__file__).resolve().parents[1]


def _run(capsys, *argv):
    """(exit status, stderr lines but the progress stage lines) of ``mgrs-design argv``."""
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, without_progress(err)


def _one_line(capsys, *argv, status=2):
    rc, lines = _run(capsys, *argv)
    assert rc == status, lines
    assert len(lines) == 1, lines
    return lines[0]


@pytest.fixture
def root(tmp_path):
    """A scratch repository root: weights/ and designs/ (JSON and headers) copied."""
    shutil.copytree(REPO / "weights", tmp_path / "weights")
    (tmp_path / "designs").mkdir()
    for f in (sorted((REPO / "designs").glob("*.json")) + sorted((REPO / "designs").glob("*.h"))
              + [REPO / "designs" / "SHA256SUMS"]):
        shutil.copy2(f, tmp_path / "designs" / f.name)
    return tmp_path


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir()) if p.is_file()}


# -- command-line syntax: argparse's message on one line, naming the flag ------------------------
def test_unknown_flag_is_one_line_naming_it(capsys):
    line = _one_line(capsys, "plant", "pitch", "--bogus")
    assert line.startswith("mgrs-design plant: error:") and "--bogus" in line


def test_unknown_loop_name_is_one_line(capsys):
    line = _one_line(capsys, "plant", "yaw")
    assert "invalid choice: 'yaw'" in line and "roll_yaw" in line


def test_missing_command_is_one_line(capsys):
    assert "COMMAND" in _one_line(capsys)


@pytest.mark.parametrize("argv, flag", [
    (("allocate", "--seed", "-1"), "--seed"),          # was a numpy traceback
    (("simulate", "--seed", "-1"), "--seed"),          # was a numpy traceback
    (("simulate", "--hours", "nan"), "--hours"),
    (("allocate", "--samples", "abc"), "--samples"),
    (("mc", "--loop", "yaw"), "--loop"),
])
def test_bad_flag_value_is_one_line_naming_the_flag(capsys, argv, flag):
    line = _one_line(capsys, *argv)
    assert flag in line and ("expected" in line or "invalid" in line)


def test_negative_counts_are_refused(capsys):
    line = _one_line(capsys, "allocate", "--samples", "-3")
    assert "--samples" in line and "found -3" in line
    line = _one_line(capsys, "mc", "--samples", "0", "--no-figures")
    assert "--samples" in line and "found 0" in line


def test_every_help_is_plain_text(capsys):
    for name in COMMANDS:
        assert main([name, "--help"]) == 0
        out = capsys.readouterr().out
        assert "``" not in out and ":mod:" not in out, name


# -- input files: file, key, expected, found ----------------------------------------------------
@pytest.mark.parametrize("content, expected", [
    (None, "expected an existing TOML file"),
    ("<dir>", "expected a readable TOML file"),
    (b"", "orbit: expected this key to be present"),
    (b"\xff\xfe bad", "expected UTF-8 encoded TOML"),
    (b"[orbit\nx = 1\n", "expected valid TOML"),
])
def test_bad_mission_file_is_one_line(capsys, tmp_path, content, expected):
    path = tmp_path / "mission.toml"
    if content == "<dir>":
        path.mkdir()
    elif content is not None:
        path.write_bytes(content)
    line = _one_line(capsys, "plant", "pitch", "--mission", path)
    assert str(path) in line and expected in line


@pytest.mark.parametrize("value, expected", [("nan", "a finite number"),
                                             ("inf", "a finite number"),
                                             ('"ten"', "a number")])
def test_bad_mission_value_names_table_and_key(capsys, root, value, expected):
    path = root / "weights" / "mission.toml"
    text = path.read_text()
    lines = [f"satellite_kg = {value}" if ln.startswith("satellite_kg") else ln
             for ln in text.splitlines()]
    path.write_text("\n".join(lines) + "\n")
    line = _one_line(capsys, "plant", "pitch", "--mission", path)
    assert "[masses] satellite_kg" in line and f"expected {expected}" in line


def test_bad_weight_file_leaves_designs_intact(capsys, root):
    before = _digests(root / "designs")
    w = root / "weights" / "pitch.toml"
    w.write_text(w.read_text().replace("at_hz = 0.1", "at_hz = nan", 1))
    line = _one_line(capsys, "design", "pitch", "--root", root)
    assert "pitch.toml" in line and "[w_d.x] at_hz" in line and "finite" in line
    assert _digests(root / "designs") == before


# -- design artifacts ----------------------------------------------------------------------------
def test_truncated_design_json_is_one_line(capsys, root):
    p = root / "designs" / "pitch.json"
    p.write_text(p.read_text()[:5000])
    line = _one_line(capsys, "check", "--no-certificate", "--root", root)
    assert "pitch.json" in line and "invalid JSON" in line


# -- outputs: a directory that cannot be written, a file in place of a directory ----------------
def test_output_directory_is_a_file(capsys, root):
    where = root / "not_a_dir"
    where.write_text("")
    line = _one_line(capsys, "mc", "--root", root, "--samples", "2", "--no-figures",
                     "--out", where)
    assert str(where) in line and "expected a directory" in line


def test_unwritable_designs_dir_is_one_line_and_keeps_files(capsys, root, monkeypatch):
    import os

    from helpers import edit_pitch_weight

    edit_pitch_weight(root)           # an input changed: the pitch files must be written
    before = _digests(root / "designs")
    real = os.mkdir

    def denied(path, *args, **kw):        # what a read-only parent directory does
        if ".stage-" in str(path):
            raise PermissionError(13, "Permission denied", str(path))
        return real(path, *args, **kw)

    monkeypatch.setattr(os, "mkdir", denied)
    line = _one_line(capsys, "design", "pitch", "--root", root)
    assert line == (f"mgrs-design design: error: {root / 'designs'}: <output set>: expected a "
                    "writable directory with room for the new files, found <Permission "
                    "denied>; the previous files are intact")
    assert _digests(root / "designs") == before


def test_file_set_is_replaced_all_or_nothing(tmp_path):
    from mgrs_design.artifact.io import atomic_write_texts

    good = tmp_path / "samples.csv"
    good.write_text("old\n")
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    with pytest.raises(OSError):                 # the second target cannot be staged
        atomic_write_texts([(good, "new\n"), (blocker / "summary.json", "{}\n")])
    assert good.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["blocker", "samples.csv"]
    atomic_write_texts([(good, "new\n"), (tmp_path / "summary.json", "{}\n")])
    assert good.read_text() == "new\n" and (tmp_path / "summary.json").read_text() == "{}\n"


def test_design_json_and_header_are_written_together(capsys, root, monkeypatch):
    import errno
    import os

    from helpers import edit_pitch_weight

    edit_pitch_weight(root)           # an input changed: the pitch files must be written
    before = _digests(root / "designs")
    real = os.write
    calls = {"n": 0}

    def disk_fills(fd, data):              # the disk fills up after the first staged file
        calls["n"] += 1
        if calls["n"] > 1:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, data)

    monkeypatch.setattr(os, "write", disk_fills)
    line = _one_line(capsys, "design", "pitch", "--root", root)
    assert "No space left on device" in line and "previous files are intact" in line
    assert _digests(root / "designs") == before           # pitch.json not replaced alone
    assert not list((root / "designs").glob(".*.tmp"))
    assert sorted(p.name for p in root.iterdir()   # no stage left (the set's lock file aside)
                  if p.name != ".designs.lock") == ["designs", "weights"]


