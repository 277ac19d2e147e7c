"""The one lazy-export mechanism of the package and its subpackages (PEP 562).

A package lists ``{submodule: [names]}``; a name is imported from its submodule on first
access and cached in the package namespace, so importing one layer does not load the others.
"""

from __future__ import annotations

import importlib
from typing import Callable, Mapping, Sequence


def lazy_exports(package: str, api: Mapping[str, Sequence[str]],
                 namespace: dict) -> tuple[Callable, Callable, list[str]]:
    """``(__getattr__, __dir__, names)`` for ``package`` exporting ``api`` lazily.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    api : mapping
        Submodule (relative to ``package``) -> names it provides.
    namespace : dict
        The package's ``globals()``, where resolved names are cached.
    """
    where = {name: module for module, names in api.items() for name in names}
    names = list(where)

    def __getattr__(name: str):
        try:
            module = where[name]
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(f".{module}", package), name)
        namespace[name] = value
        return value

    def __dir__():
        return sorted(set(names) | {k for k in namespace if not k.startswith("_")})

    return __getattr__, __dir__, names
