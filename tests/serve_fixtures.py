"""A project folder for the tuning page's tests: ``mgrs-design init`` into a temporary folder,
with the repository's committed design set copied in (``init`` writes the same weight files,
so the set is current there and ``check`` passes on it)."""

from __future__ import annotations

import shutil
from pathlib import Path

from helpers import ROOT


def init_project(dest: Path) -> Path:
    """``mgrs-design init dest`` plus the committed ``designs/`` set (certificates included);
    returns ``dest``."""
    from mgrs_design.artifact.outputset import MANIFEST_NAME
    from mgrs_design.cli import main

    assert main(["init", str(dest)]) == 0
    for loop in ("drag_free", "pitch", "roll_yaw"):
        for ext in (".json", ".h", ".certificate.npz"):
            shutil.copy2(ROOT / "designs" / f"{loop}{ext}", dest / "designs")
    shutil.copy2(ROOT / "designs" / MANIFEST_NAME, dest / "designs")
    return dest


def tree_bytes(root: Path) -> dict[str, bytes]:
    """Every file under ``weights/`` and ``designs/`` (relative path -> bytes)."""
    out = {}
    for sub in ("weights", "designs"):
        for p in sorted((root / sub).rglob("*")):
            if p.is_file() and not p.name.startswith("."):
                out[str(p.relative_to(root))] = p.read_bytes()
    return out
