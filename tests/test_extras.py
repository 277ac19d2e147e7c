"""The core runs without the ``opt`` extra; what needs it says so in one line.

Source: the packaging of the workbench (pyproject ``[project.optional-dependencies] opt``:
CasADi for ``allocate --optimize`` and :mod:`mgrs_design.models.nonlinear`). CasADi's absence
is simulated by ``sys.modules["casadi"] = None`` (Python's documented way to make an import
fail).
"""

from __future__ import annotations

import importlib
import sys

import pytest

from mgrs_design.cli import main


def test_allocate_optimize_without_casadi_names_the_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "casadi", None)
    rc = main(["allocate", "--optimize", "--samples", "10"])
    err = capsys.readouterr().err.splitlines()
    assert rc == 2 and len(err) == 1
    assert "--optimize" in err[0] and "pip install casadi" in err[0]


def test_nonlinear_models_without_casadi_name_the_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)
    monkeypatch.delitem(sys.modules, "mgrs_design.models.nonlinear", raising=False)
    with pytest.raises(ModuleNotFoundError, match=r"pip install casadi"):
        importlib.import_module("mgrs_design.models.nonlinear")


def test_design_runs_with_casadi_unimportable():
    """The synthesis path imports no optional module: ``design --dry-run`` in a fresh process
    where CasADi and Dask cannot be imported."""
    import subprocess

    code = ("import sys; sys.modules['casadi'] = None; sys.modules['dask'] = None; "
            "sys.modules['distributed'] = None; from mgrs_design.cli import main; "
            "sys.exit(main(['design', 'pitch', '--dry-run']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("pitch: gamma = ")
