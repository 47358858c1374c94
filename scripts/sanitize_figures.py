"""Helper of scripts/sanitize --record: the figures of a passed sanitizer run.

    sanitize_figures.py ROOT MODE CTEST_XML PYTEST_XML BUILD_S CTEST_S PYTEST_S TOTAL_S

PYTEST_XML is "" in mode "cpp" (ctest only: no pytest figures then).

Counts the tests that ran (JUnit XML of ctest and of pytest), writes them and the wall
times under "sanitize" -> MODE ("all": every ctest test) in docs/reliability-figures.json (the
other keys are kept as they are), and rewrites the matching <!--fig sanitize.MODE.*-->
spans of docs/reliability.md, so the page shows what the run measured
(tests/python/test_reliability_doc.py checks the two agree). Standard library only.
"""
from __future__ import annotations

import json
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def counts(junit: Path) -> tuple[int, int]:
    """(tests run, tests failed or in error) of a JUnit XML file, skipped ones not run."""
    root = ET.parse(junit).getroot()
    suites = [root] if root.tag == "testsuite" else root.findall("testsuite")
    run = bad = 0
    for s in suites:
        total, skipped = int(s.get("tests", 0)), int(s.get("skipped", 0) or 0)
        run += total - skipped
        bad += int(s.get("failures", 0)) + int(s.get("errors", 0))
    return run, bad


def main(argv: list[str]) -> int:
    root, mode, ctest_xml = Path(argv[0]), argv[1], Path(argv[2])
    with_pytest = bool(argv[3])
    build_s, ctest_s, pytest_s, total_s = (int(a) for a in argv[4:8])
    ctest_run, ctest_bad = counts(ctest_xml)
    pytest_run, pytest_bad = counts(Path(argv[3])) if with_pytest else (0, 0)
    if ctest_bad or pytest_bad or not ctest_run or (with_pytest and not pytest_run):
        print(f"not recording: ctest {ctest_run} run / {ctest_bad} failed, "
              f"pytest {pytest_run} run / {pytest_bad} failed", file=sys.stderr)
        return 1
    figures = {"ctest_tests": ctest_run, "build_s": build_s, "ctest_s": ctest_s,
               "wall_s": total_s}
    if with_pytest:
        figures.update(pytest_tests=pytest_run, pytest_s=pytest_s)

    path = root / "docs" / "reliability-figures.json"
    data = json.loads(path.read_text()) if path.exists() else {}
    data.setdefault("sanitize", {})[mode] = figures
    path.write_text(json.dumps(data, indent=2) + "\n")

    doc = root / "docs" / "reliability.md"
    text = doc.read_text()
    for key, value in figures.items():
        span = re.compile(rf"(<!--fig sanitize\.{mode}\.{key}-->)(.*?)(<!--/fig-->)", re.S)
        text = span.sub(lambda m: f"{m.group(1)}{json.dumps(value)}{m.group(3)}", text)
    doc.write_text(text)
    print(f"recorded sanitize.{mode} in {path.relative_to(root)}: {figures}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
