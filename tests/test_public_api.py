"""The one-page public API of ``mgrs_design/__init__.py`` resolves, and stays lazy."""

from __future__ import annotations

import subprocess
import sys

import mgrs_design


def test_every_public_name_resolves():
    missing = [name for name in mgrs_design.__all__ if not hasattr(mgrs_design, name)]
    assert missing == []


def test_importing_the_package_loads_no_layer():
    code = ("import sys, mgrs_design; "
            "print(sorted(m for m in sys.modules if m.startswith('mgrs_design.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    # the lazy-export helper itself is the only submodule loaded: no layer
    assert out.stdout.strip() == "['mgrs_design._lazy']"
