"""The documentation site: it builds with warnings as errors, its API reference covers every
public name (`docs/public_api.py`) and each has a docstring, and every code block of the
README and of the chapters `docs/*.md` runs (the convention: `docs/design.md`, "The
documentation")."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import time
import tomllib
import traceback
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS))
import public_api  # noqa: E402

#: Pages whose code blocks run: the README and every chapter.
PAGES = [ROOT / "README.md", *sorted(p for p in DOCS.glob("*.md") if p.name != "index.md")]
#: The marker, an HTML comment on the line before a fence (invisible on GitHub and on the site).
MARKER = re.compile(r"^<!--\s*docs-test:\s*(skip|needs-data\s+(\S+))\s*:\s*(.+?)\s*-->$")
#: "It prints `TEXT`." right after a python block: the block's last line of output is TEXT.
PRINTS = re.compile(r"\A\s*It prints `([^`]+)`")
#: An indented block that starts like these is code that would not run: fence it.
LOOKS_LIKE_CODE = re.compile(r"^(ndob |python |import |from \S+ import |make )")

#: Public kernels without a docstring. Kernel sources are left untouched in issue 20 (editing
#: one invalidates every compiled loop's cache on every machine); each is described by its
#: component class. The test fails when one of them gains a docstring, so the list shrinks.
KERNELS_WITHOUT_DOCSTRING = {
    "ndob.models.planar_kernels.mass_and_bias",
    "ndob.models.planar_kernels.solve_mass",
    "ndob.models.scara_kernels.bias_forces",
    "ndob.models.scara_kernels.coriolis_matrix",
    "ndob.models.scara_kernels.frame_jacobian",
    "ndob.models.scara_kernels.frame_placement",
    "ndob.models.scara_kernels.gravity",
    "ndob.models.scara_kernels.mass_and_bias",
    "ndob.models.scara_kernels.mass_matrix",
    "ndob.models.scara_kernels.solve_mass",
    "ndob.observers.kernels.acceleration_estimate",
    "ndob.observers.kernels.momentum_update",
    "ndob.observers.kernels.none_derivative",
    "ndob.observers.kernels.none_estimate",
    "ndob.observers.kernels.none_initial",
    "ndob.observers.kernels.none_update",
}


@dataclass(frozen=True)
class Block:
    """One code block of a page: where it starts (1-based line of its first code line),
    its language ("" for an indented block), its text, its marker, if any, and the output
    the text after it says it prints."""

    page: Path
    line: int
    language: str
    code: str
    marker: tuple[str, str, str] | None  # (action, data set, reason)
    prints: str | None

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def code_blocks(page: Path) -> list[Block]:
    """Every fenced and indented code block of a Markdown page, parsed as MyST parses it."""
    from markdown_it import MarkdownIt

    text = page.read_text(encoding="utf-8")
    lines = text.splitlines()
    blocks = []
    for token in MarkdownIt("commonmark").parse(text):
        if token.type not in ("fence", "code_block") or token.map is None:
            continue
        start = token.map[0]
        before = next((ln.strip() for ln in reversed(lines[:start]) if ln.strip()), "")
        found = MARKER.match(before)
        marker = (found[1].split()[0], found[2] or "", found[3]) if found else None
        language = token.info.strip().split()[0] if token.type == "fence" and token.info else ""
        first = start + 2 if token.type == "fence" else start + 1
        said = PRINTS.match("\n".join(lines[token.map[1] : token.map[1] + 3]))
        blocks.append(
            Block(page, first, language, token.content, marker, said[1] if said else None)
        )
    return blocks


def _skip_reason(block: Block) -> str | None:
    if block.marker is None:
        return None
    action, dataset, reason = block.marker
    if action == "skip":
        return reason
    from ndob.logs import data_dir

    return None if (data_dir() / dataset).is_dir() else f"{dataset} absent: {reason}"


def _workdir(tmp: Path) -> Path:
    """A folder where the blocks' relative paths (src/, scenarios/, examples/) resolve and
    whatever they write (`--out out/...`) stays in the test's temporary folder."""
    for name in ("src", "scenarios", "examples"):
        if (ROOT / name).exists():
            (tmp / name).symlink_to(ROOT / name)
    return tmp


def _shell_lines(code: str) -> list[tuple[int, str]]:
    """(offset of its first line, text) of each command of a shell block, a line ending in
    a backslash joined with the next as the shell joins them."""
    lines: list[tuple[int, str]] = []
    pending: tuple[int, str] | None = None
    for offset, raw in enumerate(code.splitlines()):
        start, text = pending if pending is not None else (offset, "")
        text += raw
        if text.endswith("\\"):
            pending = (start, text[:-1])
        else:
            lines.append((start, text))
            pending = None
    if pending is not None:
        lines.append(pending)
    return lines


def _run_shell(block: Block, cwd: Path) -> list[str]:
    """Each line of a shell block that invokes `ndob`, run as `python -m ndob`; other
    lines (make targets, comments) are not run. Returns the commands run."""
    ran = []
    for offset, raw in _shell_lines(block.code):
        command = raw.split(" #", 1)[0].strip()
        if not command.startswith("ndob "):
            continue
        argv = shlex.split(command)
        env = dict(os.environ, MPLBACKEND="Agg", NDOB_QUIET="1")
        proc = subprocess.run(
            [sys.executable, "-m", "ndob", *argv[1:]],
            cwd=cwd,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        if proc.returncode != 0:
            pytest.fail(
                f"{block.page.relative_to(ROOT)}:{block.line + offset}: `{command}` exited "
                f"{proc.returncode}:\n{proc.stderr[-2000:]}"
            )
        ran.append(command)
    return ran


def _check_usage(namespace: dict[str, object]) -> None:
    """docs/usage.md's first example: the loops it says are compiled are, the batch is
    labelled per sample and joint, and the realistic loop tracks its 1 rad steps."""
    import numpy as np

    result, realistic, batch = namespace["result"], namespace["realistic"], namespace["batch"]
    assert result.metadata["path"] == "compiled"  # type: ignore[attr-defined]
    assert batch.rms_error.shape == (1000, 4)  # type: ignore[attr-defined]
    assert realistic.metadata["path"] == "compiled"  # type: ignore[attr-defined]
    assert not realistic.diverged  # type: ignore[attr-defined]
    assert np.abs(realistic.q - realistic.q_d).max() < 1.5  # type: ignore[attr-defined]


#: What a page's examples must have left in their namespace, beyond running.
AFTER = {"usage.md": _check_usage}


def _run_python(block: Block, namespace: dict[str, object]) -> None:
    # Line numbers of a traceback are the page's: the code is compiled at its own offset.
    code = "\n" * (block.line - 1) + block.code
    try:
        exec(compile(code, str(block.page), "exec"), namespace)
    except Exception:
        failure = traceback.format_exc(limit=-3)
    else:
        return
    pytest.fail(f"{block.where}: the python block fails:\n{failure}", pytrace=False)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_code_block_of_the_page_runs(page, tmp_path, monkeypatch, capsys):
    """python blocks run in order in one namespace per page (a block may use an earlier
    one's names), toml blocks parse, `ndob ...` lines of sh blocks run; a block marked
    `<!-- docs-test: skip: reason -->` does not, one marked `needs-data NAME` only when
    the data set is there."""
    blocks = code_blocks(page)
    cwd = _workdir(tmp_path)
    monkeypatch.chdir(cwd)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict[str, object] = {"__name__": "__docs__"}
    skipped = []
    for block in blocks:
        if block.language == "":
            assert not LOOKS_LIKE_CODE.match(block.code), (
                f"{block.where}: an indented block that looks like code is never run; fence it "
                "with its language (```sh, ```python)"
            )
            continue
        reason = _skip_reason(block)
        if reason is not None:
            skipped.append(f"{block.where} ({block.language}): {reason}")
            continue
        if block.language == "python":
            capsys.readouterr()
            _run_python(block, namespace)
            if block.prints is not None:
                printed = capsys.readouterr().out.strip().splitlines()
                assert printed and printed[-1] == block.prints, (
                    f"{block.where}: the page says it prints {block.prints!r}, it printed "
                    f"{printed[-1:]!r}"
                )
        elif block.language == "toml":
            try:
                tomllib.loads(block.code)
            except tomllib.TOMLDecodeError as exc:
                pytest.fail(f"{block.where}: the toml block does not parse: {exc}")
        elif block.language in ("sh", "console", "bash"):
            _run_shell(block, cwd)
        else:
            pytest.fail(f"{block.where}: a ```{block.language} block: no rule runs it")
    if page.name in AFTER:
        AFTER[page.name](namespace)
    with capsys.disabled():
        for line in skipped:
            print(f"\nnot run: {line}", end="")


def test_the_markers_are_well_formed():
    """A `docs-test` comment that the marker rule does not read would silently run the block."""
    for page in [*PAGES, DOCS / "index.md"]:
        for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
            if "docs-test" in line and line.strip().startswith("<!--"):
                assert MARKER.match(line.strip()), (
                    f"{page.name}:{number}: malformed marker {line!r}"
                )


def test_every_public_name_has_a_docstring():
    names = list(public_api.public_names())
    assert len(names) > 400  # the rule found the package
    missing = sorted(name for name, obj in names if not public_api.docstring(obj))
    unexpected = sorted(set(missing) - KERNELS_WITHOUT_DOCSTRING)
    assert not unexpected, "public names without a docstring:\n" + "\n".join(unexpected)
    documented = sorted(KERNELS_WITHOUT_DOCSTRING - set(missing))
    assert not documented, "now documented, drop from KERNELS_WITHOUT_DOCSTRING: " + ", ".join(
        documented
    )


def _copy_site(tmp: Path) -> Path:
    """docs/ and examples/ as a fresh checkout has them (no build, no generated pages), with
    src/ beside them for the chapters' links to source files."""
    generated = shutil.ignore_patterns("_build", "api", "gallery", "sg_execution_times.rst")
    shutil.copytree(DOCS, tmp / "docs", ignore=generated)
    if (ROOT / "examples").is_dir():
        shutil.copytree(ROOT / "examples", tmp / "examples")
    (tmp / "src").symlink_to(ROOT / "src")
    return tmp / "docs"


def test_the_site_builds_without_warnings_and_its_reference_covers_every_public_name(tmp_path):
    """`make docs-fast` in a temporary folder: `-W --keep-going`, the gallery not executed,
    under 3 minutes; then the built inventory lists exactly the public names."""
    import ndob

    source = _copy_site(tmp_path)
    out = tmp_path / "html"
    env = dict(os.environ, MPLBACKEND="Agg")
    # the ndob this test imports is the one the site documents
    env["PYTHONPATH"] = os.pathsep.join(
        [str(Path(ndob.__file__).resolve().parents[1]), env.get("PYTHONPATH", "")]
    )
    start = time.perf_counter()
    proc = subprocess.run(
        [
            *(sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q"),
            *("-D", "plot_gallery=0", "-d", str(tmp_path / "doctrees"), str(source), str(out)),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    seconds = time.perf_counter() - start
    assert proc.returncode == 0, f"sphinx-build failed:\n{proc.stderr[-6000:]}"
    # its time is reported, not asserted: a timed test fails on a busy machine (the issue's
    # "under 3 minutes" is measured in the closing notes: 1-1.5 min on two busy cores)
    print(f"the site (gallery not executed) built in {seconds:.0f} s")

    from sphinx.util.inventory import InventoryFile

    with open(out / "objects.inv", "rb") as f:
        inventory = InventoryFile.load(f, "", lambda base, uri: uri)
    documented = {
        name
        for role in ("py:class", "py:function", "py:exception")
        for name in _inventory_names(inventory, role)
    }
    public = {name for name, _ in public_api.public_names()}
    assert public - documented == set(), "public names the reference lacks"
    assert documented - public == set(), (
        "the reference documents names the rule does not call public"
    )
    for page in PAGES[1:]:
        assert (out / page.with_suffix(".html").name).is_file(), f"{page.name} is not in the site"


def _inventory_names(inventory: object, role: str) -> set[str]:
    # Sphinx 8.2 returned a dict of roles; newer versions an `_Inventory` with `.data`.
    data = getattr(inventory, "data", inventory)
    entries = data.get(role, {})  # type: ignore[attr-defined]
    return set(entries)
