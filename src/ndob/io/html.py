"""`report.html`: a report's Markdown as one self-contained page, tables sortable.

The page is the very text of the report's `.md` file rendered by markdown-it-py (CommonMark
with its table extension, raw HTML off), so the two carry the same content by construction.
Every image the Markdown references is read from beside the `.md` file and embedded as a
`data:` URI; the page's Content-Security-Policy allows nothing else (no network, no file
but itself). A few lines of inline JavaScript sort a table by the column whose header is
clicked (again: the other way): numbers by value, the leading number of a cell such as
"0.068 ± 0.004"; then the cells without a number ("–", names) by their text, code point
by code point; rows that tie keep their order.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

from ndob.errors import ConfigError
from ndob.io.files import atomic_write_text

#: The image types a report embeds, by suffix.
IMAGE_TYPES = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg",
               ".jpeg": "image/jpeg"}  # fmt: skip

_POLICY = "default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'"

_STYLE = """
body { font-family: system-ui, sans-serif; line-height: 1.45; max-width: 72rem;
       margin: 2rem auto; padding: 0 1rem; color: #222; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.6rem; text-align: left; }
thead th { background: #f2f2f2; cursor: pointer; user-select: none; }
thead th[aria-sort="ascending"]::after { content: " \\25B2"; }
thead th[aria-sort="descending"]::after { content: " \\25BC"; }
tbody tr:nth-child(even) { background: #fafafa; }
img { max-width: 100%; height: auto; }
code { background: #f4f4f4; padding: 0 0.2rem; }
"""

_SCRIPT = """
(function () {
  function leadingNumber(text) {
    var m = text.replace(/\\u2212/g, "-").match(/^\\s*[-+]?(\\d+\\.?\\d*|\\.\\d+)(e[-+]?\\d+)?/i);
    return m ? parseFloat(m[0]) : null;
  }
  function sortBy(table, header, column) {
    var body = table.tBodies[0];
    if (!body) { return; }
    var ascending = header.getAttribute("aria-sort") !== "ascending";
    table.querySelectorAll("thead th").forEach(function (h) { h.removeAttribute("aria-sort"); });
    header.setAttribute("aria-sort", ascending ? "ascending" : "descending");
    var rows = Array.prototype.map.call(body.rows, function (row, index) {
      var cell = row.cells[column];
      var text = cell ? cell.textContent.trim() : "";
      return { row: row, index: index, text: text, value: leadingNumber(text) };
    });
    rows.sort(function (a, b) {
      var order = 0;
      if (a.value !== null && b.value !== null) { order = a.value - b.value; }
      else if (a.value !== null) { return -1; }
      else if (b.value !== null) { return 1; }
      else { order = a.text < b.text ? -1 : (a.text > b.text ? 1 : 0); }
      if (order !== 0) { return ascending ? order : -order; }
      return a.index - b.index;
    });
    rows.forEach(function (r) { body.appendChild(r.row); });
  }
  document.querySelectorAll("table").forEach(function (table) {
    table.querySelectorAll("thead th").forEach(function (header, column) {
      header.tabIndex = 0;
      header.title = "sort by this column";
      header.addEventListener("click", function () { sortBy(table, header, column); });
      header.addEventListener("keydown", function (event) {
        if (event.key === "Enter" || event.key === " ") {
          event.preventDefault();
          sortBy(table, header, column);
        }
      });
    });
  });
})();
"""


def _data_uri(folder: Path, source: str, markdown: str) -> str:
    """The image `source` (a path relative to `folder`) as a data: URI."""
    path = Path(source)
    if ":" in source or path.is_absolute() or ".." in path.parts:
        raise ConfigError(
            f"{markdown}: the image {source!r} is not a file beside the report; a "
            "self-contained page embeds only files of the report's folder"
        )
    kind = IMAGE_TYPES.get(path.suffix.lower())
    if kind is None:
        raise ConfigError(
            f"{markdown}: the image {source!r} is not of a type the page can embed "
            f"({', '.join(IMAGE_TYPES)})"
        )
    try:
        data = (folder / path).read_bytes()
    except OSError as exc:
        raise ConfigError(
            f"{markdown}: cannot read the image {source!r} it references ({exc.strerror}); "
            "write the figures before the page"
        ) from None
    return f"data:{kind};base64,{base64.b64encode(data).decode('ascii')}"


def render(markdown: str, folder: Path, where: str = "the report") -> str:
    """The page of `markdown` (module docs), its images read from `folder`."""
    from markdown_it import MarkdownIt

    parser = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = parser.parse(markdown)
    title = "ndob report"
    for k, token in enumerate(tokens):
        if token.type == "heading_open" and token.tag == "h1" and title == "ndob report":
            words = tokens[k + 1].children or ()
            title = "".join(c.content for c in words if c.type in ("text", "code_inline"))
        for child in token.children or ():
            if child.type == "image":
                child.attrSet("src", _data_uri(folder, str(child.attrGet("src")), where))
    body = parser.renderer.render(tokens, parser.options, {})
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en">',
            "<head>",
            '<meta charset="utf-8">',
            f'<meta http-equiv="Content-Security-Policy" content="{_POLICY}">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            '<link rel="icon" href="data:,">',
            f"<title>{html.escape(title)}</title>",
            f"<style>{_STYLE}</style>",
            "</head>",
            "<body>",
            body,
            f"<script>{_SCRIPT}</script>",
            "</body>",
            "</html>",
            "",
        ]
    )


def write_html(markdown_file: Path, name: str | None = None) -> Path:
    """Render `markdown_file` into `name` beside it (default: its stem + `.html`),
    atomically; returns the page's path."""
    markdown_file = Path(markdown_file)
    page = markdown_file.with_name(name or markdown_file.stem + ".html")
    text = markdown_file.read_text(encoding="utf-8")
    return atomic_write_text(page, render(text, markdown_file.parent, str(markdown_file.name)))
