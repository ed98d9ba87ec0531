"""`report.html` of `ndob run`, `ndob compare` and `ndob replay` (`ndob.io.html`).

Without a browser: the page carries the headings and every table cell of the report's
Markdown (read here with a parser of this file's own, not markdown-it), embeds each figure
the Markdown references, and names no web address. In a real headless browser (Debian's
chromium, driven by selenium): each page loads with no console error, every image has
decoded (natural size > 0), every table has the Markdown's rows, and a click on any header
sorts that column (numbers by value, then text), a second click the other way.

The three reports come from small runs: the paper's scenario for 0.5 s, test_compare's
three observers on the planar arm, and the UR10 contact log bundled with ndob.
"""

from __future__ import annotations

import base64
import html.parser
import re
import shutil
from pathlib import Path

import pytest

import ndob
from ndob.cli import main
from ndob.errors import ConfigError
from ndob.io.html import render, write_html
from ndob.scenario import bundled_scenario
from test_compare import SCENARIO as COMPARE

APT = "apt-get install -y chromium chromium-driver"


@pytest.fixture(scope="module")
def reports(tmp_path_factory) -> dict[str, tuple[Path, Path]]:  # type: ignore[no-untyped-def]
    """command → (its Markdown report, its report.html)."""
    folder = tmp_path_factory.mktemp("html")
    paper = folder / "paper.toml"
    paper.write_text(
        bundled_scenario("paper_scara").read_text().replace("duration = 20.0", "duration = 0.5")
    )
    assert main(["run", str(paper), "--out", str(folder / "run"), "--quiet"]) == 0
    compare = folder / "compare.toml"
    compare.write_text(COMPARE)  # test_compare's: its loops are compiled once for both
    args = ["--workers", "1", "--no-timing", "--quiet"]
    assert main(["compare", str(compare), "--out", str(folder / "cmp"), *args]) == 0
    contacts = Path(ndob.__file__).parent / "data" / "ur10" / "contacts.toml"
    assert main(["replay", str(contacts), "--out", str(folder / "rep")]) == 0
    return {
        "run": (folder / "run" / "report.md", folder / "run" / "report.html"),
        "compare": (folder / "cmp" / "compare.md", folder / "cmp" / "report.html"),
        "replay": (folder / "rep" / "report.md", folder / "rep" / "report.html"),
    }


# ----------------------------------------------------------------------------- Markdown, read here


def plain(text: str) -> str:
    """A Markdown cell or heading as the reader sees it: code spans' text, backslash
    escapes resolved, ** and the backticks dropped, whitespace collapsed."""
    out, k, code = [], 0, False
    while k < len(text):
        c = text[k]
        if c == "`":
            code = not code
        elif code:
            out.append(c)
        elif c == "\\" and k + 1 < len(text) and not text[k + 1].isalnum():
            out.append(text[k + 1])
            k += 1
        elif text.startswith("**", k):
            k += 1
        else:
            out.append(c)
        k += 1
    return " ".join("".join(out).split())


def cells(line: str) -> list[str]:
    """The cells of a table row: split at every | not escaped by a backslash (an escaped
    one is a | of the cell, in a code span too)."""
    parts = re.split(r"(?<!\\)\|", line.strip())
    return [plain(p.replace("\\|", "|")) for p in parts[1:-1]]


def markdown_outline(text: str) -> tuple[list[str], list[list[list[str]]], int]:
    """(headings, tables as lists of rows of cells (header row first), images)."""
    lines = text.splitlines()
    headings = [plain(m.group(2)) for ln in lines if (m := re.match(r"^(#{1,6}) (.*)$", ln))]
    tables, k = [], 0
    while k < len(lines):
        is_table = (
            lines[k].startswith("|")
            and k + 1 < len(lines)
            and re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", lines[k + 1].strip())
        )
        if not is_table:
            k += 1
            continue
        rows = [cells(lines[k])]
        k += 2
        while k < len(lines) and lines[k].startswith("|"):
            rows.append(cells(lines[k]))
            k += 1
        tables.append(rows)
    images = len(re.findall(r"!\[[^\]]*\]\([^)]+\)", text))
    return headings, tables, images


class Outline(html.parser.HTMLParser):
    """Headings, tables (rows of cell texts) and image sources of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.headings: list[str] = []
        self.tables: list[list[list[str]]] = []
        self.images: list[str] = []
        self._text: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("th", "td") or re.fullmatch(r"h[1-6]", tag):
            self._text = []
        elif tag == "img":
            self.images.append(dict(attrs)["src"] or "")

    def handle_endtag(self, tag: str) -> None:
        if self._text is None:
            return
        text = " ".join("".join(self._text).split())
        if tag in ("th", "td"):
            self.tables[-1][-1].append(text)
            self._text = None
        elif re.fullmatch(r"h[1-6]", tag):
            self.headings.append(text)
            self._text = None

    def handle_data(self, data: str) -> None:
        if self._text is not None:
            self._text.append(data)


def outline_of(page: str) -> Outline:
    parser = Outline()
    parser.feed(page)
    return parser


# ----------------------------------------------------------------------------- without a browser


@pytest.mark.parametrize("command", ["run", "compare", "replay"])
def test_the_page_carries_the_reports_headings_tables_and_figures(reports, command) -> None:  # type: ignore[no-untyped-def]
    markdown, page_path = reports[command]
    text, page = markdown.read_text(), page_path.read_text()
    headings, tables, images = markdown_outline(text)
    got = outline_of(page)
    assert got.headings == headings
    assert got.tables == tables
    assert len(tables) >= 2 and images >= 2
    assert len(got.images) == images
    for src in got.images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert re.search(r"(https?|ftp|file)://", page, re.I) is None  # no address to fetch
    assert set(re.findall(r'(?:src|href)="([a-z]+):', page)) == {"data"}


def test_the_writer_embeds_images_and_refuses_what_it_cannot_embed(tmp_path) -> None:  # type: ignore[no-untyped-def]
    (tmp_path / "fig.svg").write_text("<svg/>")
    report = tmp_path / "r.md"
    report.write_text(
        "# A \\| b `c*`\n\n| x | y \\| z |\n|---|---|\n| **1** | `a\\|b` |\n\n![f](fig.svg)\n"
    )
    page = write_html(report).read_text()
    got = outline_of(page)
    assert got.headings == ["A | b c*"]
    assert got.tables == [[["x", "y | z"], ["1", "a|b"]]]
    assert got.images == ["data:image/svg+xml;base64," + base64.b64encode(b"<svg/>").decode()]
    assert "<title>A | b c*</title>" in page
    for source, match in [
        ("http://example.org/f.png", "is not a file beside the report"),
        ("../f.png", "is not a file beside the report"),
        ("f.gif", "not of a type the page can embed"),
        ("missing.png", "cannot read the image 'missing.png'"),
    ]:
        with pytest.raises(ConfigError, match=match):
            render(f"![x]({source})\n", tmp_path)


# ----------------------------------------------------------------------------- in a browser


@pytest.fixture(scope="module")
def browser():  # type: ignore[no-untyped-def]
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if chromium is None or driver is None:
        pytest.skip(f"chromium and chromedriver are not installed: {APT} (.ci/run does)")
    webdriver = pytest.importorskip("selenium.webdriver", reason="pip install selenium")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    session = webdriver.Chrome(options=options, service=Service(driver))
    yield session
    session.quit()


def leading_number(text: str) -> float | None:
    """The number a cell starts with (the page's sort key), else None."""
    m = re.match(r"\s*[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?", text.replace("\u2212", "-"), re.I)
    return float(m.group(0)) if m else None


def sort_keys(column: list[str], ascending: bool = True) -> list[tuple[int, float, str]]:
    """The cells' keys in the order the page must put them: cells that start with a number
    by its value, then the others by their text (each part reversed when descending)."""
    keys = [(0, n, "") if (n := leading_number(v)) is not None else (1, 0.0, v) for v in column]
    numbers = sorted(k for k in keys if k[0] == 0)
    words = sorted(k for k in keys if k[0] == 1)
    return numbers + words if ascending else numbers[::-1] + words[::-1]


#: For table arguments[0], for each column: its cells, then (aria-sort, cells) after one
#: click on its header and after a second one.
SORT_EVERY_COLUMN = """
const table = document.querySelectorAll('table')[arguments[0]];
const column = c => Array.from(table.tBodies[0].rows).map(r => r.cells[c].textContent.trim());
return Array.from(table.querySelectorAll('thead th')).map((th, c) => {
  const before = column(c);
  th.click();
  const ascending = [th.getAttribute('aria-sort'), column(c)];
  th.click();
  return [before, ascending, [th.getAttribute('aria-sort'), column(c)]];
});
"""


def column_of(browser, table: int, column: int) -> list[str]:  # type: ignore[no-untyped-def]
    return browser.execute_script(  # type: ignore[no-any-return]
        "return Array.from(document.querySelectorAll('table')[arguments[0]].tBodies[0].rows)"
        ".map(r => r.cells[arguments[1]].textContent.trim());",
        table,
        column,
    )


@pytest.mark.parametrize("command", ["run", "compare", "replay"])
def test_the_page_loads_renders_its_images_and_tables_and_sorts(browser, reports, command) -> None:  # type: ignore[no-untyped-def]
    from selenium.webdriver.common.by import By

    markdown, page = reports[command]
    _, tables, images = markdown_outline(markdown.read_text())
    browser.get_log("browser")  # drop what an earlier page left
    browser.get(page.as_uri())
    assert browser.execute_script("return document.readyState") == "complete"
    sizes = browser.execute_script(
        "return Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight]);"
    )
    assert len(sizes) == images
    assert all(done and w > 0 and h > 0 for done, w, h in sizes), sizes
    rows = browser.execute_script(
        "return Array.from(document.querySelectorAll('table')).map(t => t.tBodies[0].rows.length);"
    )
    assert rows == [len(t) - 1 for t in tables]
    # Every header clicked twice (the clicks dispatched in the page, one script per table)
    for k in range(len(tables)):
        for before, ascending, descending in browser.execute_script(SORT_EVERY_COLUMN, k):
            assert sorted(ascending[1]) == sorted(before)  # the same rows
            assert ascending[0] == "ascending" and descending[0] == "descending"
            assert [sort_keys([v])[0] for v in ascending[1]] == sort_keys(before, True)
            assert [sort_keys([v])[0] for v in descending[1]] == sort_keys(before, False)
    # and one header of the page clicked by the mouse
    header = browser.find_elements(By.CSS_SELECTOR, "table thead th")[1]
    before = column_of(browser, 0, 1)
    header.click()
    assert [sort_keys([v])[0] for v in column_of(browser, 0, 1)] == sort_keys(before, True)
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert errors == []
