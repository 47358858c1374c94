"""Markdown + HTML reports of the studies: one Markdown source, rendered to HTML by
markdown-it-py."""
from __future__ import annotations

import html
from pathlib import Path
from typing import Iterable, Optional, Sequence, Tuple

__all__ = ["write_report", "markdown_to_html", "cell"]


def cell(x, spec=".1f") -> str:
    """A table cell: "–" for a missing value, numbers formatted with ``spec``, anything
    else (booleans, text) as it prints."""
    if x is None:
        return "–"
    return format(x, spec) if isinstance(x, (int, float)) and not isinstance(x, bool) else str(x)


def write_report(out: Path, title: str, lines: Sequence[str],
                 figures: Iterable[Tuple[str, str]] = (), *,
                 gallery_at: Optional[int] = None) -> None:
    """Write ``out/report.md`` and ``out/report.html``: a title, the Markdown ``lines``
    and a figure gallery of (file, caption) pairs, each figure numbered and captioned.

    The gallery goes before ``lines[gallery_at]``; by default after the first table of
    ``lines`` (the summary: summary first, figures next, details after), or after the
    lines if they hold no table."""
    lines = list(lines)
    figures = list(figures)
    at = _after_first_table(lines) if gallery_at is None else gallery_at
    gallery = []
    if figures:
        gallery = ["", "## Figures", ""]
        for k, (path, caption) in enumerate(figures, 1):
            gallery += [f"![{caption}]({path})", "", f"*Figure {k}.* {caption}", ""]
    md = [f"# {title}", "", *lines[:at], *gallery, *lines[at:]]
    text = "\n".join(md)
    (out / "report.md").write_text(text)
    (out / "report.html").write_text(markdown_to_html(text, title))


def _after_first_table(lines) -> int:
    start = next((i for i, x in enumerate(lines) if x.lstrip().startswith("|")), None)
    if start is None:
        return len(lines)
    end = start
    while end < len(lines) and lines[end].lstrip().startswith("|"):
        end += 1
    return end


def markdown_to_html(text: str, title: str) -> str:
    """A self-contained HTML page of the Markdown ``text``: CommonMark with tables
    (markdown-it-py), raw HTML in the source escaped, a small inline style sheet."""
    from markdown_it import MarkdownIt  # deferred: only report writers need it

    body = MarkdownIt("commonmark", {"html": False}).enable("table").render(text)
    return ("<!doctype html><html><head><meta charset='utf-8'><title>"
            f"{html.escape(title)}</title><style>body{{font-family:sans-serif;max-width:1100px;"
            "margin:auto}}table{border-collapse:collapse}td,th{border:1px solid #999;"
            "padding:2px 6px}img{max-width:100%}</style></head><body>" + body + "</body></html>")
