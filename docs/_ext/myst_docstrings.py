"""Docstrings parsed as MyST Markdown inside autodoc and autosummary.

ndob's docstrings are Markdown: code in single backticks, equations in indented blocks,
absolute values written |x|. Parsed as reST, the last alone gave ~100 "undefined
substitution" errors. This extension wraps every docstring autodoc reads in a
`myst-docstring` directive, whose content MyST parses into the page, and gives autosummary's
tables a first sentence escaped for reST.
"""

from __future__ import annotations

import re
from typing import Any

from docutils import nodes
from docutils.utils import new_document
from myst_parser.parsers.sphinx_ import MystParser
from sphinx.ext import autosummary
from sphinx.util.docutils import SphinxDirective

DIRECTIVE = ".. myst-docstring::"
_BACKTICKS = re.compile(r"(`+[^`]*`+)")
_REST_SPECIAL = re.compile(r"([\\*|_<>\[\]])")
_SENTENCE_END = re.compile(r"(?<!\bal)(?<!\be\.g)(?<!\bi\.e)\.(\s+[A-Z(]|$)")


class MystDocstring(SphinxDirective):
    """The docstring's lines, parsed as MyST Markdown."""

    has_content = True

    def run(self) -> list[nodes.Node]:
        document = self.state.document
        source, _ = self.get_source_info()
        inner = new_document(source, document.settings)
        inner.reporter = document.reporter
        MystParser().parse("\n".join(self.content), inner)
        return list(inner.children)


def wrap(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    """autodoc-process-docstring: the docstring becomes one `myst-docstring` directive."""
    if not any(line.strip() for line in lines) or (lines and lines[0] == DIRECTIVE):
        return
    body = ["   " + line if line.strip() else "" for line in lines]
    lines[:] = [DIRECTIVE, "", *body, ""]


def _escape(text: str) -> str:
    """Markdown inline text as reST: code spans kept (default_role is code), the rest escaped."""
    parts = _BACKTICKS.split(text)
    out = []
    for i, part in enumerate(parts):
        if i % 2:  # a code span: "\ " (nothing, in reST) lets it touch a letter or a bracket
            out.append("\\ " + part + "\\ ")
        else:
            out.append(_REST_SPECIAL.sub(r"\\\1", part))
    return "".join(out)


def extract_summary(doc: list[str], document: Any) -> str:
    """The first sentence of a wrapped docstring, for autosummary's tables."""
    if doc and doc[0] == DIRECTIVE:
        doc = [line[3:] for line in doc[2:]]
    paragraph: list[str] = []
    for line in doc:
        if not line.strip():
            if paragraph:
                break
            continue
        paragraph.append(line.strip())
    text = " ".join(paragraph)
    outside = _BACKTICKS.sub(lambda m: "x" * len(m.group(0)), text)  # no cut inside code
    end = _SENTENCE_END.search(outside)
    return _escape(text[: end.start() + 1] if end else text)


def setup(app: Any) -> dict[str, Any]:
    app.add_directive("myst-docstring", MystDocstring)
    app.connect("autodoc-process-docstring", wrap)
    autosummary.extract_summary = extract_summary  # type: ignore[assignment]
    return {"parallel_read_safe": True, "parallel_write_safe": True}
