"""The report's Markdown → HTML rendering (markdown-it-py, CommonMark + tables)."""
from asecli.report.markdown import cell, markdown_to_html, write_report


def test_heading_table_code_and_image_render(tmp_path):
    lines = ["Limits by the `mu` method, q < 0 is the continuation.", "",
             "## Limits", "",
             "| method | q upper [Pa] | note |", "|---|---|---|",
             f"| `mu` | {cell(9312.456)} | {cell(None)} |",
             f"| p | {cell(9312.4)} | a <b> tag |"]
    write_report(tmp_path, "Case 1 & friends", lines, [("locus.png", "Root locus")])
    page = (tmp_path / "report.html").read_text()
    md = (tmp_path / "report.md").read_text()
    assert md.startswith("# Case 1 & friends\n") and "![Root locus](locus.png)" in md
    assert page.startswith("<!doctype html>") and "<style>" in page  # self-contained
    assert "<title>Case 1 &amp; friends</title>" in page
    assert "<h1>Case 1 &amp; friends</h1>" in page and "<h2>Limits</h2>" in page
    assert "<h2>Figures</h2>" in page
    # inline code, not raw back-ticks; text escaped, raw HTML not passed through
    assert "<code>mu</code>" in page and "`" not in page
    assert "q &lt; 0" in page and "a &lt;b&gt; tag" in page and "<b>" not in page
    # a real table: header cells, one row per line, cells in order
    assert "<table>" in page and "<th>method</th>" in page and "<th>q upper [Pa]</th>" in page
    assert "<td><code>mu</code></td>\n<td>9312.5</td>\n<td>–</td>" in page
    assert page.count("<tr>") == 3
    assert '<img src="locus.png" alt="Root locus"' in page


def test_markdown_to_html_wraps_a_fragment():
    page = markdown_to_html("plain *text*", "T")
    assert "<p>plain <em>text</em></p>" in page and page.endswith("</body></html>")
