"""Ctrl-C and SIGTERM: one line and exit 130 / 143 at every moment, the old set intact.

Source: the README ("Ctrl-C at any moment prints one line and exits 130") and
:mod:`mgrs_design.interrupts`. Measured before: a Ctrl-C during figure writing printed
"Exception ignored ... KeyboardInterrupt" from a matplotlib weak-reference callback, carried on,
wrote the new set and exited 0; one just after a commit (or after the command returned) ended
the process by the signal with no line; one during the start-up imports ended in
``ImportError: initialization failed`` (a C extension's module initialisation turning the
``KeyboardInterrupt`` into an ``ImportError``).

Each moment is reached deterministically: a driver process installs a hook at that moment
(an import being executed, a weak-reference callback inside ``savefig``, the switch of the
commit, the interpreter's exit) that sends the signal to its own process.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from mgrs_design import interrupts
from mgrs_design.commands._progress import without_progress

REPO = Path(__file__).resolve().parents[1]

DRIVER = r'''
import os, signal, sys, time, weakref
hook, sig, args = sys.argv[1], getattr(signal, sys.argv[2]), sys.argv[3:]


def fire():
    os.kill(os.getpid(), sig)
    for _ in range(50):              # let the handler run here, inside the hooked moment
        time.sleep(0.001)


if hook == "import":                 # while `control` is being imported
    class Finder:
        def find_spec(self, name, path=None, target=None):
            if name == "control":
                sys.meta_path.remove(self)
                fire()
            return None
    sys.meta_path.insert(0, Finder())
elif hook == "savefig":              # in a weak-reference callback inside savefig
    import PIL.Image
    real = PIL.Image.Image.save

    class Node:
        pass

    def save(self, *a, **kw):
        node = Node()
        keep = weakref.ref(node, lambda ref: fire())
        del node                     # the callback runs: an exception there is "ignored"
        return real(self, *a, **kw)
    PIL.Image.Image.save = save
elif hook == "commit":               # right after the switch of the commit
    from mgrs_design import interrupts
    real_note = interrupts.note_written

    def note_written(path):
        real_note(path)
        os.kill(os.getpid(), sig)    # held back until the commit is complete
    interrupts.note_written = note_written
sys.argv = ["mgrs-design", *args]
from mgrs_design.cli import main
status = main()
if hook == "exit":                   # after the command returned, before the interpreter exits
    fire()
sys.exit(status)
'''


def _env():
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.fixture
def run(tmp_path):
    script = tmp_path / "driver.py"
    script.write_text(DRIVER)

    def go(hook, sig, *args):
        proc = subprocess.run([sys.executable, script, hook, sig, *map(str, args)],
                              capture_output=True, text=True, env=_env(), cwd=tmp_path,
                              timeout=600)
        return proc.returncode, without_progress(proc.stderr), proc.stderr
    return go


@pytest.fixture
def root(tmp_path):
    root = tmp_path / "project"
    shutil.copytree(REPO / "weights", root / "weights")
    shutil.copytree(REPO / "designs", root / "designs", ignore=shutil.ignore_patterns("mc"))
    return root


def _state(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir()) if p.is_file()} if folder.is_dir() else {}


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if ".stage-" in p.name or ".old-" in p.name)


MC = ("mc", "--loop", "pitch", "--samples", "3", "--no-certificate")


@pytest.mark.parametrize("sig, status", [("SIGINT", 130), ("SIGTERM", 143)])
def test_signal_during_the_imports_is_one_line(run, root, sig, status):
    rc, lines, err = run("import", sig, "design", "all", "--dry-run", "--root", root)
    assert "Traceback" not in err and "ImportError" not in err, err
    assert rc == status and len(lines) == 1 and "interrupted" in lines[0], err


def test_sigint_in_a_callback_during_savefig_is_one_line_and_keeps_the_old_set(run, root,
                                                                                tmp_path):
    out = tmp_path / "mc"
    rc, lines, err = run("none", "SIGINT", *MC, "--seed", "1", "--root", root, "--out", out)
    assert rc in (0, 1), err
    old = _state(out / "pitch")
    assert "mc_pitch.png" in old
    rc, lines, err = run("savefig", "SIGINT", *MC, "--seed", "2", "--root", root, "--out", out)
    assert "Exception ignored" not in err and "Traceback" not in err, err
    assert rc == 130 and len(lines) == 1 and lines[0] == "mgrs-design mc: interrupted (Ctrl-C)"
    assert _state(out / "pitch") == old and _leftovers(tmp_path) == []


@pytest.mark.parametrize("sig, status, what", [("SIGINT", 130, "Ctrl-C"),
                                               ("SIGTERM", 143, "SIGTERM")])
def test_signal_just_after_the_commit_says_the_set_was_written(run, root, tmp_path, sig,
                                                                status, what):
    out = tmp_path / "mc"
    rc, lines, err = run("commit", sig, *MC, "--no-figures", "--root", root, "--out", out)
    assert "Traceback" not in err, err
    assert rc == status and len(lines) == 1, err
    assert lines[0] == (f"mgrs-design mc: interrupted ({what}); written in full before the "
                        f"signal: {out / 'pitch'}")
    assert set(_state(out / "pitch")) == {"SHA256SUMS", "samples.csv", "summary.json"}


@pytest.mark.parametrize("sig, status", [("SIGINT", 130), ("SIGTERM", 143)])
def test_signal_after_the_command_returned_is_one_line(run, tmp_path, sig, status):
    rc, lines, err = run("exit", sig, "init", tmp_path / "new")
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert rc == status and len(lines) == 1 and "interrupted" in lines[0], err
    assert (tmp_path / "new" / "weights" / "mission.toml").is_file()


# -- the mechanism in one process -----------------------------------------------------------------
INIT_SWALLOWS = '''
import os, signal, time
try:                                 # as a C extension's module initialisation does
    os.kill(os.getpid(), signal.SIGINT)
    for _ in range(50):
        time.sleep(0.001)
except KeyboardInterrupt:
    raise ImportError("initialization failed") from None
done = True
'''

IMPORTER = r'''
import sys, time
sys.path.insert(0, sys.argv[1])
from mgrs_design import interrupts
if sys.argv[2] == "handlers":
    interrupts.install()
    interrupts.set_active(True)
try:
    import swallows
    print("imported", swallows.done, flush=True)
    time.sleep(2.0)                  # the deferred signal is raised here, in the caller
    print("not interrupted")
except interrupts.Interrupted as exc:
    print("interrupted", exc.signum)
except ImportError as exc:
    print("ImportError", exc)
'''


@pytest.mark.parametrize("mode, expected", [
    ("handlers", ["imported True", "interrupted 2"]),
    ("python", ["ImportError initialization failed"]),      # without them: what users saw
])
def test_an_import_is_never_interrupted_the_signal_follows_it(tmp_path, mode, expected):
    (tmp_path / "swallows.py").write_text(INIT_SWALLOWS)
    (tmp_path / "importer.py").write_text(IMPORTER)
    proc = subprocess.run([sys.executable, tmp_path / "importer.py", tmp_path, mode],
                          capture_output=True, text=True, env=_env(), timeout=60)
    assert proc.stdout.split("\n")[:len(expected)] == expected, (proc.stdout, proc.stderr)


def test_a_deferred_section_raises_its_signal_at_the_end():
    interrupts.install()
    interrupts.set_active(True)
    try:
        seen = []
        with pytest.raises(interrupts.Interrupted) as info:
            with interrupts.deferred():
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(100):          # the handler runs, records, does not raise
                    seen.append(1)
                seen.append("end of the section")
        assert info.value.signum == signal.SIGTERM and seen[-1] == "end of the section"
        assert interrupts.EXIT_STATUS[info.value.signum] == 143
    finally:
        interrupts.set_active(False)
        interrupts.uninstall()
        interrupts.reset()
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_the_line_names_the_sets_written_before_the_signal():
    interrupts.reset()
    try:
        assert interrupts.message(signal.SIGINT, "mc") == "mgrs-design mc: interrupted (Ctrl-C)"
        interrupts.note_written("/x/pitch")
        assert interrupts.message(signal.SIGTERM, "mc") == (
            "mgrs-design mc: interrupted (SIGTERM); written in full before the signal: /x/pitch")
    finally:
        interrupts.reset()


def test_a_signal_while_the_command_unwinds_does_not_interrupt_its_clean_up():
    """Once the command's Interrupted is raised, a later delivery (the 20 ms retry of a signal
    deferred in a plotting callback, or a second Ctrl-C) is recorded but not raised again: the
    clean-up of an output set's staging folder is not split by it."""
    from mgrs_design import interrupts

    interrupts.install("mc")
    interrupts.set_active(True, "mc")
    try:
        with pytest.raises(interrupts.Interrupted):
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):           # the handler runs between bytecodes
                pass
        os.kill(os.getpid(), signal.SIGINT)  # during the clean-up: recorded, not raised
        for _ in range(1000):
            pass
        assert interrupts.pending() == signal.SIGINT
    finally:
        interrupts.set_active(False)
        interrupts.uninstall()
        interrupts.reset()
