"""The built wheel works outside any checkout (slow: builds, installs into a fresh venv).

Source: the acceptance of the project-folder work: from a fresh venv with the built wheel, in a
temporary folder outside any checkout, ``mgrs-design init my-mission && cd my-mission &&
mgrs-design design all && mgrs-design check && mgrs-design simulate --hours 8`` works, and so
does each command with ``--root my-mission`` from another directory. The committed designs are
the reference gammas (same inputs, same code: the same numbers, to the equivalence rule of a
norm on another CPU). The run is the documented 8 h validation: with the model environment a
1 h run's lowest r_c bin holds the SRP step of an eclipse entry (1.2x the requirement at
11 mHz, seed 0), which 8 h of Welch segments average down (0.74x).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def _run(cmd, cwd, env, ok=(0,)):
    r = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                       timeout=1800)
    assert r.returncode in ok, f"{cmd}: rc={r.returncode}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    return r.stdout if ok == (0,) else f"rc={r.returncode}\n{r.stdout}\n{r.stderr}"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(bin directory, work folder, environment) of a fresh venv holding the built wheel."""
    base = tmp_path_factory.mktemp("wheel")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["OPENBLAS_NUM_THREADS"] = "1"
    _run([sys.executable, "-m", "build", "--wheel", "--outdir", base / "dist", REPO], REPO, env)
    [wheel] = sorted((base / "dist").glob("mgrs_design-*.whl"))
    venv.create(base / "venv", with_pip=True)
    bindir = base / "venv" / "bin"
    _run([bindir / "python", "-m", "pip", "install", "--quiet", wheel], base, env)
    work = base / "work"                          # outside the checkout
    work.mkdir()
    assert not any((p / ".git").exists() for p in (work, *work.parents))
    return bindir, work, env


def test_wheel_init_design_check_outside_a_checkout(installed):
    bindir, work, env = installed
    mg = bindir / "mgrs-design"
    _run([mg, "init", "my-mission"], work, env)
    root = work / "my-mission"
    _run([mg, "design", "all"], root, env)
    out = _run([mg, "check", "--no-certificate"], root, env)
    assert sum(1 for line in out.splitlines()
               if line.startswith("ok ") and "designs/" in line and ".json:" in line) == 3, out
    for loop in ("drag_free", "pitch", "roll_yaw"):
        ours = json.loads((root / "designs" / f"{loop}.json").read_text())["gamma"]
        ref = json.loads((REPO / "designs" / f"{loop}.json").read_text())["gamma"]
        assert ours == pytest.approx(ref, rel=1e-6), loop
    out = _run([mg, "simulate", "--hours", "8"], root, env)
    assert out.strip().splitlines()[-1].startswith("PASS simulate: every gate met"), out
    assert (root / "build" / "simulate").is_dir()
    # design and check already take --root: from another directory
    other = work / "elsewhere"
    other.mkdir()
    _run([mg, "design", "pitch", "--root", root], other, env)
    _run([mg, "check", "--no-certificate", "--root", root], other, env)


def _designed(bindir, work, env):
    mg = bindir / "mgrs-design"
    root = work / "my-mission"
    if not (root / "designs" / "pitch.json").exists():
        _run([mg, "init", "my-mission"], work, env)
        _run([mg, "design", "all"], root, env)
    return mg, root


def test_wheel_design_plant_allocate_with_root_from_another_directory(installed):
    """The commands that find their project with find_root: strict."""
    bindir, work, env = installed
    mg, root = _designed(bindir, work, env)
    other = work / "elsewhere-owned"
    other.mkdir()
    for argv in (["design", "pitch"], ["plant", "pitch", "--json"],
                 ["allocate", "--json", "--samples", "20"]):
        _run([mg, *argv, "--root", root], other, env)
    assert list(other.iterdir()) == []


def test_wheel_check_figures_simulate_mc_with_root_from_another_directory(installed):
    bindir, work, env = installed
    mg, root = _designed(bindir, work, env)
    other = work / "elsewhere2"
    other.mkdir()
    for argv in (["check", "--no-certificate"], ["figures"], ["simulate", "--hours", "8"]):
        _run([mg, *argv, "--root", root], other, env)
    # mc exits 1 when a sample misses a requirement (docs/robustness.md: the noise-scale corners
    # of the box do); what this test asks is that it ran in the project and wrote there
    out = _run([mg, "mc", "--samples", "20", "--no-figures", "--no-certificate", "--root", root],
               other, env, ok=(0, 1))
    assert (Path(root) / "build" / "mc" / "drag_free").is_dir(), out
    assert not (other / "build").exists() and not (other / "designs").exists()
