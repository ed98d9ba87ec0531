"""autosummary resolves a dotted name that is a module to that module.

A package may bind a submodule's name to something else: `ndob.analysis` exports the
function `lyapunov` of its module `ndob.analysis.lyapunov`. autosummary looks the name up
as an attribute of the package first, so it documented the function under the module's name
and never the module's own public names. Here a name that imports as a module is that module.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

from sphinx.ext import autosummary

_attribute_first = autosummary._import_by_name


def _import_by_name(name: str, grouped_exception: bool = True) -> tuple[Any, Any, str]:
    try:
        module = importlib.import_module(name)
    except ImportError:
        return _attribute_first(name, grouped_exception)
    package = name.rpartition(".")[0]
    if package in sys.modules:
        return module, sys.modules[package], package
    return module, None, name


def setup(app: Any) -> dict[str, Any]:
    autosummary._import_by_name = _import_by_name
    return {"parallel_read_safe": True, "parallel_write_safe": True}
