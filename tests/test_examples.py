"""The gallery scripts (`examples/plot_*.py`) are well formed, without running them.

The documentation build executes them (sphinx-gallery); these checks are what that build
needs of each script's text: it compiles, its module docstring opens with a reST title
underlined with `=`, it states its warm and first-run times (a warm run under a minute,
the issue's bound), it is split into `# %%` cells, and it uses ndob's public names only.
"""

from __future__ import annotations

import ast
import py_compile
import re
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(EXAMPLES.glob("plot_*.py"))
RUN_TIME = re.compile(
    r"Runs in about (\d+(?:\.\d+)?) s once its loops are compiled; the first run compiles "
    r"them, about (\d+(?:\.\d+)?) s\."
)


def test_there_are_gallery_scripts() -> None:
    assert len(SCRIPTS) >= 8, [p.name for p in SCRIPTS]


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_script_compiles(script: Path, tmp_path: Path) -> None:
    py_compile.compile(str(script), cfile=str(tmp_path / "out.pyc"), doraise=True)


def _docstring(script: Path) -> str:
    doc = ast.get_docstring(ast.parse(script.read_text(encoding="utf-8")), clean=True)
    assert doc, f"{script.name} has no module docstring"
    return doc


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_title_is_a_rest_heading(script: Path) -> None:
    lines = _docstring(script).splitlines()
    assert len(lines) >= 2, f"{script.name}: the docstring needs a title and its underline"
    title, underline = lines[0], lines[1]
    assert title.strip() and title == title.strip(), f"{script.name}: bad title {title!r}"
    assert set(underline) == {"="}, f"{script.name}: underline the title with '='"
    assert len(underline) >= len(title), f"{script.name}: the underline is shorter than the title"


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_states_its_run_times(script: Path) -> None:
    text = " ".join(_docstring(script).split())
    match = RUN_TIME.search(text)
    assert match, f"{script.name}: the docstring must state 'Runs in about N s once ...'"
    warm, first = float(match.group(1)), float(match.group(2))
    assert warm < 60.0, f"{script.name}: a gallery item must run in under a minute warm"
    assert first >= warm, f"{script.name}: the first run ({first} s) compiles, so it is slower"


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_split_into_cells(script: Path) -> None:
    cells = [line for line in script.read_text(encoding="utf-8").splitlines() if line == "# %%"]
    assert len(cells) >= 2, f"{script.name}: split the script into '# %%' cells"


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_uses_public_names_only(script: Path) -> None:
    private = []
    for node in ast.walk(ast.parse(script.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("ndob"):
            parts = [*(node.module or "").split("."), *(a.name for a in node.names)]
            private += [p for p in parts if p.startswith("_")]
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("ndob"):
                    private += [p for p in alias.name.split(".") if p.startswith("_")]
        elif isinstance(node, ast.Attribute) and node.attr.startswith("_"):
            if not (node.attr.startswith("__") and node.attr.endswith("__")):
                private.append(node.attr)
    assert not private, f"{script.name} uses private names: {private}"
