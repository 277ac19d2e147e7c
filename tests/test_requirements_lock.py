"""requirements.lock pins every dependency that pyproject.toml declares, with hashes, inside
its ranges; the environment ``make`` built holds exactly those versions."""

from __future__ import annotations

import re
import sys
import tomllib
from importlib import metadata

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from helpers import ROOT

_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s\\;]+)")


def _pins() -> dict[str, str]:
    pins, name = {}, None
    hashes: dict[str, int] = {}
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        m = _PIN.match(line)
        if m:
            name = canonicalize_name(m.group(1))
            pins[name] = m.group(2)
            hashes[name] = 0
        elif line.strip().startswith("--hash=sha256:") and name is not None:
            hashes[name] += 1
    assert pins and all(hashes.values()), [n for n, k in hashes.items() if not k]
    return pins


def _declared() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return [Requirement(r) for r in project["dependencies"] + project["optional-dependencies"]["dev"]]


def test_every_declared_dependency_is_pinned_with_hashes_inside_its_range():
    pins = _pins()
    for req in _declared():
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name} is declared in pyproject.toml but not pinned; run make lock"
        assert req.specifier.contains(pins[name], prereleases=True), (
            f"{req.name}=={pins[name]} in requirements.lock is outside {req.specifier}")


@pytest.mark.skipif(sys.prefix != str(ROOT / ".venv"),
                    reason="the installed versions are the lock's only in the environment make builds")
def test_the_environment_make_built_holds_the_locked_versions():
    pins = _pins()
    wrong = {}
    for name, version in pins.items():
        try:
            got = metadata.version(name)
        except metadata.PackageNotFoundError:
            got = None
        if got != version:
            wrong[name] = (version, got)
    assert not wrong, f"locked (want, installed): {wrong}; run make clean && make venv"
