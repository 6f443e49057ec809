"""Lazy exports for the package's ``__init__`` modules.

A package lists the names it exports and the module each one is defined in; a name is imported
on first access (PEP 562 module ``__getattr__``), so that importing a package costs nothing
until a name is used: numpy-only users never load pydrake, whose systems take most of a
second to import.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_exports(
    package: str, exports: dict[str, list[str]]
) -> tuple[Callable[[str], object], Callable[[], list[str]], list[str]]:
    """``(__getattr__, __dir__, __all__)`` for ``package`` exporting ``exports``: a mapping of
    module (relative to ``package``, e.g. ``"optimizer"``, or absolute from ``drake_grasp``
    with a leading ``"drake_grasp."``) to the names it defines."""
    where: dict[str, str] = {}
    for module, names in exports.items():
        path = module if module.startswith("drake_grasp") else f"{package}.{module}"
        for name in names:
            if name in where:
                raise ValueError(f"{package} exports {name!r} twice")
            where[name] = path
    namespace = importlib.import_module(package).__dict__

    def __getattr__(name: str):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(where))

    return __getattr__, __dir__, sorted(where)
