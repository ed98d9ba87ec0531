"""The rules of scenario keys, under their former name: they live in `ndob.fields`, at the
bottom of the package, so that components can give their keys without importing this
package (kept for code that imports them from here)."""

from ndob.fields import (
    REQUIRED,
    Field,
    choice,
    fill,
    gains,
    integer,
    names,
    nonnegative,
    positive,
    real,
    reals,
    refuse_unknown,
    table,
    text,
    vector,
    vectors,
)

__all__ = [
    "REQUIRED",
    "Field",
    "choice",
    "fill",
    "gains",
    "integer",
    "names",
    "nonnegative",
    "positive",
    "real",
    "reals",
    "refuse_unknown",
    "table",
    "text",
    "vector",
    "vectors",
]
