"""The case-1 HTML report as a browser shows it: headless Chromium loads the page, no
console error, every image loaded, the figure gallery before the detail sections."""
import html
import json
import re
import shutil
import subprocess

import pytest

from conftest import run_cli

CHROMIUM = shutil.which("chromium")

# Appended to a copy of the page: after load, the state of every <img> and any script or
# resource error goes into the DOM, which --dump-dom prints.
PROBE = """<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message || e.target.src)),
                        true);
window.addEventListener('load', () => {
  const imgs = [...document.images].map(i => ({src: i.getAttribute('src'),
                                                complete: i.complete, width: i.naturalWidth}));
  const out = document.createElement('pre');
  out.id = 'probe';
  out.textContent = JSON.stringify({imgs, errors: window.__errors});
  document.body.appendChild(out);
});
</script>"""


@pytest.fixture(scope="module")
def case1_report(tmp_path_factory):
    root = tmp_path_factory.mktemp("html")
    r = run_cli("case", "1", "--quick", "--quiet", "--report", root / "report",
                "--cache", root / "cache")
    assert r.returncode == 0, r.stderr
    return root / "report"


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="Debian chromium not installed (scripts/common.sh)")
def test_case1_report_renders_in_chromium(case1_report, tmp_path):
    page = (case1_report / "report.html").read_text()
    assert page.count("<img") >= 3
    probe = case1_report / "probe.html"
    probe.write_text(page.replace("</body>", PROBE + "</body>"))
    profile = tmp_path / "profile"  # a private profile: nothing shared with other runs
    r = subprocess.run([CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox",
                        "--enable-logging=stderr", "--v=0", f"--user-data-dir={profile}",
                        "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    m = re.search(r'<pre id="probe">(.*?)</pre>', r.stdout, re.S)
    assert m, "the probe did not run: " + r.stdout[-500:]
    state = json.loads(html.unescape(m.group(1)))
    assert state["errors"] == []
    # console messages of the page (not Chromium's own diagnostics) are logged as CONSOLE
    console = [x for x in r.stderr.splitlines() if "CONSOLE" in x]
    assert console == []
    assert len(state["imgs"]) == page.count("<img")
    bad = [i for i in state["imgs"] if not (i["complete"] and i["width"] > 0)]
    assert bad == [], bad


def test_case1_report_gallery_before_details(case1_report):
    md = (case1_report / "report.md").read_text()
    headings = [x for x in md.splitlines() if x.startswith("## ")]
    assert "## Figures" in headings
    # the summary table, then the figures, then the detail sections
    first_table = md.index("\n|")
    assert first_table < md.index("## Figures") < md.index("## Instability limits")
    captions = re.findall(r"^\*Figure (\d+)\.\* \S", md, re.M)
    assert captions and captions == [str(k) for k in range(1, len(captions) + 1)]
    assert len(captions) == md.count("![")
