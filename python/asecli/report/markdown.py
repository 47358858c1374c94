"""Markdown + HTML reports of the studies: one Markdown source, rendered to HTML by
markdown-it-py."""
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
    """A self-contained HTML page of the Markdown ``text``: CommonMark with tables
    (markdown-it-py), raw HTML in the source escaped, a small inline style sheet."""
    from markdown_it import MarkdownIt  # deferred: only report writers need it

    body = MarkdownIt("commonmark", {"html": False}).enable("table").render(text)
    return ("<!doctype html><html><head><meta charset='utf-8'><title>"
            f"{html.escape(title)}</title><style>body{{font-family:sans-serif;max-width:1100px;"
            "margin:auto}}table{border-collapse:collapse}td,th{border:1px solid #999;"
            "padding:2px 6px}img{max-width:100%}</style></head><body>" + body + "</body></html>")
