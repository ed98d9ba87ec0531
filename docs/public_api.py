"""What "public name" means for ndob: the one rule the API reference renders and the
docstring test checks.

A module is public when no part of its dotted name starts with an underscore. Its public
names are the classes and functions (numba kernels included) *defined* in it whose names
do not start with an underscore; a name a module only imports is public where it is
defined, so every object is documented once. This is what `sphinx.ext.autosummary`
renders, recursively, with `autosummary_imported_members = False` (`docs/conf.py`);
`tests/test_docs.py` compares the built reference's inventory with `public_names()` and
fails on a public name without a docstring.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections.abc import Iterator
from types import ModuleType
from typing import Any


def public_modules(package: str = "ndob") -> list[str]:
    """Every public module of `package`, the package itself first, in import order."""
    root = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(root.__path__, package + "."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


def defining_module(obj: Any) -> str | None:
    """The module a class, function or numba kernel is defined in (None for anything else)."""
    py_func = getattr(obj, "py_func", None)  # a numba dispatcher: its Python function
    if py_func is not None and inspect.isfunction(py_func):
        return str(py_func.__module__)
    if inspect.isclass(obj) or inspect.isfunction(obj):
        return str(obj.__module__)
    return None


def is_public(module: str, name: str, obj: Any) -> bool:
    """Whether `obj`, found as `module.name`, is a public name of `module`."""
    return not name.startswith("_") and defining_module(obj) == module


def public_names(package: str = "ndob") -> Iterator[tuple[str, Any]]:
    """(dotted name, object) for every public name of every public module of `package`."""
    for module_name in public_modules(package):
        module: ModuleType = importlib.import_module(module_name)
        for name, obj in sorted(vars(module).items()):
            if is_public(module_name, name, obj):
                yield f"{module_name}.{name}", obj


def docstring(obj: Any) -> str:
    """The object's own docstring (a kernel's is its Python function's), stripped."""
    target = getattr(obj, "py_func", obj)
    return (target.__doc__ or "").strip()
