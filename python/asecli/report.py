"""Markdown + HTML reports of the studies: one Markdown source, a minimal HTML rendering."""
from __future__ import annotations

import html
from pathlib import Path
from typing import Iterable, Sequence, Tuple

__all__ = ["write_report", "markdown_to_html", "cell"]


def cell(x, spec=".1f") -> str:
    """A table cell: "–" for a missing value, numbers formatted with ``spec``, anything
    else (booleans, text) as it prints."""
    if x is None:
        return "–"
    return format(x, spec) if isinstance(x, (int, float)) and not isinstance(x, bool) else str(x)


def write_report(out: Path, title: str, lines: Sequence[str],
                 figures: Iterable[Tuple[str, str]] = ()) -> None:
    """Write ``out/report.md`` and ``out/report.html``: a title, the Markdown ``lines``
    and a figure section of (file, caption) pairs."""
    md = [f"# {title}", "", *lines]
    figures = list(figures)
    if figures:
        md += ["", "## Figures", ""]
        for path, caption in figures:
            md += [f"![{caption}]({path})", ""]
    text = "\n".join(md)
    (out / "report.md").write_text(text)
    (out / "report.html").write_text(markdown_to_html(text, title))


def markdown_to_html(text: str, title: str) -> str:
    """Enough Markdown for this report: headings, tables, images, paragraphs."""
    body, table = [], []

    def flush_table():
        if table:
            rows = [r.strip("|").split("|") for r in table if not set(r) <= set("|-")]
            head, *rest = rows
            body.append("<table><tr>" + "".join(f"<th>{html.escape(c.strip())}</th>" for c in head)
                        + "</tr>" + "".join("<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>"
                                                             for c in r) + "</tr>" for r in rest)
                        + "</table>")
            table.clear()

    for line in text.splitlines():
        if line.startswith("|"):
            table.append(line)
            continue
        flush_table()
        if line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            body.append(f"<h{level}>{html.escape(line[level:].strip())}</h{level}>")
        elif line.startswith("!["):
            alt, src = line[2:].split("](")
            body.append(f'<p><img src="{html.escape(src[:-1])}" alt="{html.escape(alt)}" '
                        'style="max-width:100%"></p>')
        elif line.strip():
            body.append(f"<p>{html.escape(line)}</p>")
    flush_table()
    return ("<!doctype html><html><head><meta charset='utf-8'><title>"
            f"{html.escape(title)}</title><style>body{{font-family:sans-serif;max-width:1100px;"
            "margin:auto}}table{border-collapse:collapse}td,th{border:1px solid #999;"
            "padding:2px 6px}</style></head><body>" + "\n".join(body) + "</body></html>")
