"""The examples in the docstrings of the public API page and the linear-systems core run."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = ["mgrs_design", "mgrs_design.linsys", "mgrs_design.linsys.arrays",
           "mgrs_design.linsys.balance", "mgrs_design.linsys.freq", "mgrs_design.linsys.lft",
           "mgrs_design.linsys.partitioned", "mgrs_design.linsys.stability"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.attempted > 0, f"{name}: no examples found"
    assert result.failed == 0
