"""The committed designs stay the same designs under another CPU's floating-point kernels.

OpenBLAS picks its kernels by CPU (``OPENBLAS_CORETYPE`` forces a set; it is read once, when
NumPy loads, so each case runs in a fresh interpreter) and NumPy its SIMD loops
(``NPY_DISABLE_CPU_FEATURES`` turns the optional ones off). Under each, ``design all`` on a
copy of the committed set must keep every file byte for byte (the recomputed designs are
equivalent, :mod:`mgrs_design.certification.equivalence`) and ``check`` must pass. A kernel set the CPU
cannot run is skipped with the reason; on another architecture (aarch64, macOS) the same
checks run with that machine's own kernels, ``make test`` (see docs/export.md).
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import ROOT, copy_project

# kernel set -> CPU flags (Linux /proc/cpuinfo) it needs
OPENBLAS_KERNELS = {
    "SkylakeX": {"avx512f", "avx512bw", "avx512dq", "avx512vl"},
    "Haswell": {"avx2", "fma"},
    "Sandybridge": {"avx"},
    "Prescott": {"pni"},
}


def _cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def _numpy_dispatch() -> str:
    from numpy._core._multiarray_umath import __cpu_dispatch__
    return " ".join(__cpu_dispatch__)


def _cases():
    x86 = platform.machine().lower() in ("x86_64", "amd64")
    flags = _cpu_flags()
    for name, needs in OPENBLAS_KERNELS.items():
        why = ("OpenBLAS kernel names are per architecture: x86-64 only" if not x86 else
               f"this CPU lacks {sorted(needs - flags)}" if not needs <= flags else None)
        yield pytest.param({"OPENBLAS_CORETYPE": name}, id=f"openblas-{name}",
                           marks=[pytest.mark.skip(reason=why)] if why else [])
    yield pytest.param({"NPY_DISABLE_CPU_FEATURES": "<dispatch>"}, id="numpy-baseline-simd")


def _run(root: Path, env_extra: dict, *argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, **env_extra, "OPENBLAS_NUM_THREADS": "1"}
    if env.get("NPY_DISABLE_CPU_FEATURES") == "<dispatch>":
        env["NPY_DISABLE_CPU_FEATURES"] = _numpy_dispatch()
    code = ("import sys; from mgrs_design.cli import main; "
            f"sys.exit(main({list(argv) + ['--root', str(root)]!r}))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, env=env, timeout=600)


@pytest.mark.parametrize("env_extra", _cases())
def test_design_all_keeps_the_committed_files_and_check_passes_under_other_kernels(
        tmp_path, env_extra):
    root = copy_project(tmp_path / "p")
    before = {p.name: p.read_bytes() for p in (root / "designs").iterdir()}
    done = _run(root, env_extra, "design", "all")
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.count("  kept ") == 3, done.stdout
    after = {p.name: p.read_bytes() for p in (root / "designs").iterdir()}
    assert after == before, sorted(n for n in after if after[n] != before.get(n))
    done = _run(root, env_extra, "check", "--no-certificate")
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.count("ok ") == 3


@pytest.mark.slow
@pytest.mark.parametrize("env_extra", _cases())
def test_check_rebuild_passes_under_other_kernels(tmp_path, env_extra):
    root = copy_project(tmp_path / "p")
    done = _run(root, env_extra, "check", "--no-certificate", "--rebuild")
    assert done.returncode == 0, done.stderr[-2000:]
    assert "ok rebuild:" in done.stdout
