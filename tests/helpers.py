"""Helpers shared by the tests (imported as ``helpers``; pytest puts ``tests/`` on the path)."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
"""The repository root (every test runs from there, see ``conftest.py``)."""


def random_stable_arrays(rng, n, p, m, *, strictly_proper=False):
    """Seeded random stable ``(A, B, C, D)`` (python-control's ``rss`` draws from the global
    numpy generator): a Gaussian ``A`` shifted left of its spectral abscissa, so its
    eigenvectors are generically well conditioned."""
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.05, 1.0)) * np.eye(n)
    B = rng.standard_normal((n, m))
    C = rng.standard_normal((p, n))
    D = np.zeros((p, m)) if strictly_proper else rng.standard_normal((p, m))
    return A, B, C, D


def dense_sigma_max(sys, w):
    """``sigma_max(C (j w I - A)^-1 B + D)`` by plain dense solves at each ``w`` (rad/s): the
    textbook formula, independent of the package's evaluators."""
    A, B, C, D = (np.asarray(getattr(sys, k), dtype=float) for k in "ABCD")
    n = A.shape[0]
    R = np.linalg.solve(1j * w[:, None, None] * np.eye(n) - A,
                        np.broadcast_to(B.astype(complex), (w.size,) + B.shape))
    return np.linalg.svd(C @ R + D, compute_uv=False)[:, 0]


def digest(*arrays) -> str:
    """sha256 of the bytes of some float arrays (and reprs of scalars)."""
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(np.asarray(a, dtype=float)).tobytes())
    return h.hexdigest()


def fresh_process_output(code: str, *, hash_seed: str = "12345") -> str:
    """stdout of ``code`` run in a new interpreter (another ``PYTHONHASHSEED``, nothing
    cached): the reference for "same inputs, same bytes" across processes."""
    env = {**os.environ, "PYTHONHASHSEED": hash_seed,
           "PYTHONPATH": os.pathsep.join([str(ROOT / "tests"), str(ROOT)])}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT, env=env)
    return out.stdout.strip()


def copy_project(dest: Path) -> Path:
    """``weights/`` and the committed design set (JSON, headers, the certificates present,
    manifest) copied to ``dest``."""
    import shutil

    from mgrs_design.artifact.outputset import MANIFEST_NAME

    shutil.copytree(ROOT / "weights", dest / "weights")
    (dest / "designs").mkdir()
    for loop in ("drag_free", "pitch", "roll_yaw"):
        for ext in (".json", ".h", ".certificate.npz"):
            if ext == ".json" or ext == ".h" or (ROOT / "designs" / f"{loop}{ext}").is_file():
                shutil.copy2(ROOT / "designs" / f"{loop}{ext}", dest / "designs")
    shutil.copy2(ROOT / "designs" / MANIFEST_NAME, dest / "designs")
    return dest


def edit_pitch_weight(root: Path) -> None:
    """Change one value of ``weights/pitch.toml`` (the W_u gain by 1 %): a real input change,
    so that ``design`` must write the pitch files instead of keeping the committed ones."""
    w = Path(root) / "weights" / "pitch.toml"
    text = w.read_text()
    assert "gain = 1.0e3" in text
    w.write_text(text.replace("gain = 1.0e3", "gain = 1.01e3", 1))


def one_error_line(capsys, *argv, status: int = 2) -> str:
    """Run the CLI in process; its stderr must be one line (no traceback, no warning) and its
    exit status ``status``. Returns that line."""
    from mgrs_design.cli import main

    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert "Traceback" not in err and "Warning" not in err, err
    lines = err.splitlines()
    assert rc == status, lines
    assert len(lines) == 1, lines
    return lines[0]


def edit_once(path: Path, pattern: str, replacement: str) -> None:
    """Replace the one line of ``path`` matching ``pattern`` (multiline regex)."""
    import re

    text, count = re.subn(pattern, replacement, path.read_text(), count=1, flags=re.MULTILINE)
    assert count == 1, pattern
    path.write_text(text)
