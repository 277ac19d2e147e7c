"""Concurrent writers take turns on an output set; readers during a write see one whole set.

Source: docs/export.md, "Output sets" (the advisory lock of :mod:`mgrs_design.artifact.setlock`
held from staging to commit; staging folders removed only when their owner is gone; readers
holding the lock shared). Measured before the lock: two processes committing one set at once
failed about a third of their commits with "No such file or directory", and once left
``designs/`` without ``drag_free.h`` although ``SHA256SUMS`` listed it (the clean-up at the start
of a commit removed the other process's live staging folder); ``check`` started during a
``design all`` reported "content digest ... changed after it was written" for a set that was
merely being replaced.

The writer processes replace ``os.fsync`` by a no-op: durability is not under test here, the
locking is, and without the fsyncs a commit takes ~5 ms instead of ~30 ms.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mgrs_design.artifact.outputset import (MANIFEST_NAME, commit_set, load_manifest,
                                            read_set, reading)

REPO = Path(__file__).resolve().parents[1]
COMMITS = 300

WRITER = r'''
import os, sys
os.fsync = lambda fd: None
from mgrs_design.artifact.outputset import commit_set
target, tag, n, mode = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
other = {"a": "b", "b": "a"}.get(tag)
for i in range(n):
    if mode == "loops":      # as `design <loop>`: its files new, the other loop's carried over
        commit_set(target, {f"{tag}.json": f"{tag} {i}\n", f"{tag}.h": f"{tag} {i} header\n"},
                   carry=[f"{other}.json", f"{other}.h"], keep_other_files=True)
    elif mode == "whole":    # as `mc` or `simulate`: a whole new set each time
        commit_set(target, {f"f{k}.txt": f"{tag} {i} {k}\n" * (1 + i % 7) for k in range(4)})
    else:                    # swap: two fixed sets, alternately (a reader's worst case)
        commit_set(target, {f"f{k}.txt": (f"{i % 2} {k}\n" * (3 + 5 * (i % 2))) for k in range(4)})
    if os.environ.get("STOP_FILE") and os.path.exists(os.environ["STOP_FILE"]):
        break
print("done", flush=True)
'''


def _env(**extra):
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", **extra)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _writers(tmp_path, target, mode, tags, n=COMMITS, **env):
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    return [subprocess.Popen([sys.executable, script, target, tag, str(n), mode],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=_env(**env)) for tag in tags]


def _whole(target: Path) -> dict[str, bytes]:
    """Every member the manifest lists, present with its digest; nothing else staged."""
    listed = load_manifest(target)["files"]
    got = read_set(target, listed)
    assert set(got) == set(listed)
    stray = [p.name for p in target.parent.iterdir()
             if ".stage-" in p.name or ".old-" in p.name]
    assert stray == [], stray
    return got


def _finish(procs, timeout=120):
    for p in procs:
        out, err = p.communicate(timeout=timeout)
        assert p.returncode == 0 and out.strip() == "done", err[-2000:]


def test_two_processes_committing_one_set_take_turns_and_leave_it_whole(tmp_path):
    target = tmp_path / "set"
    commit_set(target, {f"f{k}.txt": "start\n" for k in range(4)})
    t0 = time.monotonic()
    _finish(_writers(tmp_path, target, "whole", ["p", "q"]))
    got = _whole(target)
    assert sorted(got) == [f"f{k}.txt" for k in range(4)]
    tags = {raw.split()[0] for raw in got.values()}
    rounds = {raw.split()[1] for raw in got.values()}
    assert len(tags) == 1 and len(rounds) == 1, got          # one commit's files, not a mix
    assert time.monotonic() - t0 < 60


def test_two_loops_redesigned_at_once_keep_every_listed_file(tmp_path):
    """The ``designs/`` case: each writer replaces its loop and carries the other's files;
    every file the final manifest lists is there (no ``drag_free.h`` missing)."""
    target = tmp_path / "designs"
    commit_set(target, {"a.json": "a -1\n", "a.h": "a -1 header\n", "b.json": "b -1\n",
                        "b.h": "b -1 header\n"}, keep_other_files=True)
    _finish(_writers(tmp_path, target, "loops", ["a", "b"]))
    got = _whole(target)
    assert sorted(got) == ["a.h", "a.json", "b.h", "b.json"]
    for tag in "ab":                      # each loop's JSON and header from one commit
        assert got[f"{tag}.h"].split()[:2] == got[f"{tag}.json"].split()[:2]
    assert got["a.json"] == f"a {COMMITS - 1}\n".encode()
    assert got["b.json"] == f"b {COMMITS - 1}\n".encode()


def test_a_reader_during_a_writer_never_sees_a_mixed_set(tmp_path):
    """``read_set`` and the ``check`` way of reading (the manifest first, each file later,
    inside :func:`reading`) while another process swaps two sets: never a digest mismatch."""
    target = tmp_path / "set"
    names = [f"f{k}.txt" for k in range(4)]
    commit_set(target, {n: "x\n" for n in names})
    stop = tmp_path / "stop"
    writer, = _writers(tmp_path, target, "swap", ["w"], n=100000, STOP_FILE=str(stop))
    reads = 0
    try:
        deadline = time.monotonic() + 6.0
        while time.monotonic() < deadline and writer.poll() is None:
            got = read_set(target, names)                     # raises on a mismatch
            assert len({raw for raw in got.values()}) <= 4
            assert len({len(raw.splitlines()) for raw in got.values()}) == 1, got
            with reading(target):
                listed = load_manifest(target)["files"]
                time.sleep(0.002)                             # as check: files read later
                for name in names:
                    raw = (target / name).read_bytes()
                    assert hashlib.sha256(raw).hexdigest() == listed[name], name
            reads += 1
    finally:
        stop.write_text("")
        _finish([writer])
    assert reads > 50
    _whole(target)


@pytest.fixture
def project(tmp_path):
    root = tmp_path / "project"
    shutil.copytree(REPO / "weights", root / "weights")
    shutil.copytree(REPO / "designs", root / "designs", ignore=shutil.ignore_patterns("mc"))
    return root


SWAP_DESIGNS = r'''
import os, sys
os.fsync = lambda fd: None
from pathlib import Path
from mgrs_design.artifact.outputset import commit_set
designs, stop = Path(sys.argv[1]), Path(sys.argv[2])
names = [f"{l}{e}" for l in ("drag_free", "pitch", "roll_yaw") for e in (".json", ".h")]
a = {n: (designs / n).read_bytes() for n in names}
b = dict(a, **{"pitch.json": a["pitch.json"] + b"\n"})     # another valid set: other bytes
i = 0
print("started", flush=True)
while not stop.exists():
    commit_set(designs, b if i % 2 else a, keep_other_files=True)
    i += 1
print("done", i, flush=True)
'''


def test_check_during_design_commits_reports_no_tampering(project, tmp_path):
    """``check`` while another process keeps replacing ``designs/`` by one of two valid sets:
    it reads one whole set (the writer waits for it), so no "changed after it was written"."""
    script = tmp_path / "swap.py"
    script.write_text(SWAP_DESIGNS)
    stop = tmp_path / "stop"
    writer = subprocess.Popen([sys.executable, script, project / "designs", stop],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=_env())
    try:
        assert writer.stdout.readline().strip() == "started"
        time.sleep(0.5)                                       # a few commits first
        check = subprocess.run([sys.executable, "-m", "mgrs_design", "check", "--no-certificate",
                                "--root", project],
                               capture_output=True, text=True, env=_env(), timeout=300)
    finally:
        stop.write_text("")
    out, err = writer.communicate(timeout=60)
    assert writer.returncode == 0 and int(out.split()[-1]) > 2, err[-2000:]
    assert "changed after" not in check.stderr and "content digest" not in check.stderr, \
        check.stderr
    assert "Traceback" not in check.stderr and check.returncode in (0, 1), check.stderr
    assert "pitch.json" in check.stdout + check.stderr          # it did read the set
