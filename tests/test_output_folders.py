"""``--out``: a command writes only where its own manifest says the folder is its own.

Source: the README's promise ("nothing of yours is ever lost") and docs/export.md, "Output
folders": a command never deletes or replaces a file that its previous manifest did not list;
an output set holding anything else is refused with one line before any work starts; a project
folder, a folder holding ``weights/`` or ``designs/``, and a project's own ``weights/`` and
``designs/`` are never output folders. Measured before the rule: ``mc --loop pitch --out DIR``
deleted every file at DIR's top level (with ``--out`` the project folder: ``README.md``,
``Makefile``, ``pyproject.toml`` and a user's notes), exit 0.
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

import pytest

from mgrs_design.artifact.outputset import (MANIFEST_NAME, commit_set, foreign_entries,
                                            read_set, require_own)
from mgrs_design.cli import main
from mgrs_design.commands._progress import without_progress
from mgrs_design.errors import ArtifactError

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def root(tmp_path):
    """A project folder (the repository's inputs and designs) with a user's files in it."""
    root = tmp_path / "project"
    shutil.copytree(REPO / "weights", root / "weights")
    shutil.copytree(REPO / "designs", root / "designs", ignore=shutil.ignore_patterns("mc"))
    for name in ("README.md", "Makefile", "notes.txt"):
        (root / name).write_text(f"the user's {name}\n")
    return root


def _tree(folder: Path) -> dict[str, str]:
    """sha256 of every file under ``folder`` (lock files aside: they hold no data)."""
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.name.endswith(".lock")}


def _one_line(capsys, *argv, status=2) -> str:
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    lines = without_progress(err)
    assert "Traceback" not in err and rc == status and len(lines) == 1, (rc, err)
    return lines[0]


MC = ("mc", "--loop", "pitch", "--samples", "3", "--no-certificate", "--no-figures")


@pytest.mark.parametrize("argv", [
    MC,
    ("budget", "--hours", "1", "--no-figures"),
    ("simulate", "--hours", "0.06", "--no-figures"),
    ("figures",),
], ids=["mc", "budget", "simulate", "figures"])
def test_out_equal_to_the_project_folder_is_refused_and_nothing_changes(capsys, root, argv):
    before = _tree(root)
    line = _one_line(capsys, *argv, "--root", root, "--out", root)
    assert f"{root}: --out:" in line and "weights/ and designs/" in line, line
    assert _tree(root) == before


@pytest.mark.parametrize("held", ["weights", "designs"])
def test_out_into_a_folder_holding_weights_or_designs_is_refused(capsys, root, tmp_path, held):
    other = tmp_path / "other"
    (other / held).mkdir(parents=True)
    (other / held / "keep.toml").write_text("x = 1\n")
    line = _one_line(capsys, *MC, "--root", root, "--out", other)
    assert f"{other}: --out:" in line and f"{held}/" in line
    assert (other / held / "keep.toml").read_text() == "x = 1\n"
    assert sorted(p.name for p in other.iterdir()) == [held]


def test_out_into_the_projects_designs_folder_is_refused(capsys, root):
    before = _tree(root)
    line = _one_line(capsys, "budget", "--hours", "1", "--root", root, "--out", root / "designs")
    assert "the project's own designs/ folder" in line
    assert _tree(root) == before


def test_mc_into_a_folder_of_user_files_writes_a_loop_sub_folder_and_keeps_them(capsys, root,
                                                                                tmp_path):
    out = tmp_path / "results"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    (out / "old").mkdir()
    (out / "old" / "run.csv").write_text("1,2\n")
    before = _tree(out)
    rc = main([str(a) for a in (*MC, "--root", root, "--out", out)])
    capsys.readouterr()
    assert rc in (0, 1)
    assert {k: v for k, v in _tree(out).items() if not k.startswith("pitch/")} == before
    assert sorted(p.name for p in (out / "pitch").iterdir()) == [
        MANIFEST_NAME, "samples.csv", "summary.json"]
    read_set(out / "pitch", ["samples.csv", "summary.json"])      # a whole, verified set
    # a second run replaces its own set, and nothing else
    rc = main([str(a) for a in (*MC, "--root", root, "--out", out)])
    capsys.readouterr()
    assert rc in (0, 1) and (out / "notes.txt").read_text() == "mine\n"


def test_a_users_file_in_a_loop_folder_is_refused_before_any_work(capsys, root, tmp_path):
    out = tmp_path / "results"
    (out / "pitch").mkdir(parents=True)
    (out / "pitch" / "mine.txt").write_text("mine\n")
    line = _one_line(capsys, *MC, "--root", root, "--out", out)
    assert f"{out / 'pitch'}: --out:" in line and "mine.txt" in line
    assert "nothing was written or removed" in line
    assert sorted(p.name for p in (out / "pitch").iterdir()) == ["mine.txt"]


def test_budget_into_a_folder_of_user_files_is_refused_and_keeps_them(capsys, root, tmp_path):
    out = tmp_path / "b"
    out.mkdir()
    (out / "paper.pdf").write_bytes(b"%PDF")
    line = _one_line(capsys, "budget", "--hours", "1", "--root", root, "--out", out)
    assert f"{out}: --out:" in line and "paper.pdf" in line
    assert sorted(p.name for p in out.iterdir()) == ["paper.pdf"]


def test_mc_help_promises_a_sub_folder_per_loop(capsys):
    assert main(["mc", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split()).replace("sub- folder", "sub-folder")
    assert "one sub-folder per loop" in text and "refused" in text


# -- the rule itself, at the commit ---------------------------------------------------------------
def test_commit_refuses_a_folder_holding_a_file_its_manifest_does_not_list(tmp_path):
    target = tmp_path / "set"
    commit_set(target, {"a.txt": "1\n"})
    (target / "user.txt").write_text("mine\n")          # appears after the up-front check
    with pytest.raises(ArtifactError, match=r"user\.txt.*nothing was written or removed"):
        commit_set(target, {"a.txt": "2\n"})
    assert (target / "user.txt").read_text() == "mine\n"
    assert read_set(target, ["a.txt"]) == {"a.txt": b"1\n"}


def test_commit_refuses_a_folder_without_a_manifest_that_is_not_empty(tmp_path):
    target = tmp_path / "set"
    target.mkdir()
    (target / MANIFEST_NAME).write_text("abc  some-users-checksums\n")   # not ours
    with pytest.raises(ArtifactError, match=MANIFEST_NAME):
        commit_set(target, {"a.txt": "1\n"})
    assert (target / MANIFEST_NAME).read_text() == "abc  some-users-checksums\n"


def test_commit_refuses_another_commands_set(tmp_path):
    target = tmp_path / "set"
    commit_set(target, {"samples.csv": "1\n", "summary.json": "{}\n"})
    assert foreign_entries(target, owns=("samples.csv", "summary.json")) == []
    assert foreign_entries(target, owns=("budget.json", "budget_*.png")) == [
        "samples.csv", "summary.json"]
    with pytest.raises(ArtifactError, match="samples.csv"):
        commit_set(target, {"budget.json": "{}\n"}, owns=("budget.json", "budget_*.png"))
    assert read_set(target, ["samples.csv"]) == {"samples.csv": b"1\n"}


def test_the_design_set_keeps_a_users_file_it_does_not_list(tmp_path):
    """``designs/`` (``keep_other_files``): a user's file is carried into every new set."""
    target = tmp_path / "designs"
    commit_set(target, {"a.json": "1\n"}, keep_other_files=True)
    (target / "notes.txt").write_text("mine\n")
    commit_set(target, {"a.json": "2\n"}, keep_other_files=True)
    assert (target / "notes.txt").read_text() == "mine\n"
    assert read_set(target, ["a.json"]) == {"a.json": b"2\n"}


def test_a_set_of_its_own_files_with_its_build_folder_is_accepted(tmp_path):
    target = tmp_path / "set"
    commit_set(target, {"summary.json": "{}\n"})
    (target / "build").mkdir()                          # a compiled-controller build folder
    require_own(target, owns=("summary.json",))
    commit_set(target, {"summary.json": "{\"a\": 1}\n"})
    assert (target / "build").is_dir()
