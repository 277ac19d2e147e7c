"""Ctrl-C during ``mc --jobs 2`` ends the worker processes at once (the brief: exit 130 with
one line "at any moment"; a Ctrl-C must not wait minutes for the running chunks).

Source of the expectation: the CLI's documented exit status (README: Ctrl-C prints one line and
exits 130). Measured before the fix: the parent exited 130 but its two spawned workers, which
ignore SIGINT, kept computing their 50-sample chunks for about a minute with the parent's
stderr still open, so a caller reading the output waited for them.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mgrs_design.commands._progress import without_progress

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("delay_s", [5.0, 8.0])
def test_brief_sigint_during_mc_workers_ends_them_and_exits_130(tmp_path, delay_s):
    shutil.copytree(REPO / "weights", tmp_path / "weights")
    shutil.copytree(REPO / "designs", tmp_path / "designs", ignore=shutil.ignore_patterns("mc"))
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "mgrs_design", "mc", "--loop", "drag-free", "--samples", "2000",
         "--jobs", "2", "--no-figures", "--root", str(tmp_path), "--out", str(tmp_path / "out")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True, cwd=tmp_path,
        start_new_session=True)
    time.sleep(delay_s)
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.monotonic()
    try:
        # the pipes close only when every process holding them (the workers too) has ended
        _, err = proc.communicate(timeout=60)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    waited = time.monotonic() - t0
    if proc.returncode == 0:
        pytest.skip("the run ended before the signal")
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert proc.returncode == 130, err
    lines = without_progress(err)
    assert len(lines) == 1 and "interrupted" in lines[0], lines
    assert waited < 30, f"the workers held the output open for {waited:.0f} s after Ctrl-C"
